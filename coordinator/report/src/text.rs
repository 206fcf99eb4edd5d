//! Tables of text, written as Markdown for report.md or aligned for the terminal, and the
//! number formats they share.

pub struct Table {
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl Table {
    pub fn new(header: &[&str]) -> Table {
        Table {
            header: header.iter().map(|h| h.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    pub fn markdown(&self) -> String {
        let line = |cells: &[String]| format!("| {} |\n", cells.join(" | "));
        let rule = vec!["---".to_string(); self.header.len()];
        let mut out = line(&self.header) + &line(&rule);
        for row in &self.rows {
            out += &line(row);
        }
        out
    }

    /// Columns padded to their widest cell.
    pub fn aligned(&self) -> String {
        let widths: Vec<usize> = (0..self.header.len())
            .map(|i| {
                std::iter::once(&self.header)
                    .chain(&self.rows)
                    .map(|row| row.get(i).map_or(0, |c| c.chars().count()))
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        let line = |cells: &[String]| {
            let padded: Vec<String> = cells
                .iter()
                .zip(&widths)
                .map(|(c, w)| format!("{c:<w$}"))
                .collect();
            padded.join("  ").trim_end().to_string() + "\n"
        };
        std::iter::once(&self.header)
            .chain(&self.rows)
            .map(|row| line(row))
            .collect()
    }
}

/// A value with `digits` decimals, or "n/a".
pub fn num(value: Option<f64>, digits: usize) -> String {
    value
        .filter(|v| v.is_finite())
        .map_or("n/a".into(), |v| format!("{v:.digits$}"))
}

/// A ratio such as "3.52x", or "n/a".
pub fn times(value: Option<f64>) -> String {
    value
        .filter(|v| v.is_finite())
        .map_or("n/a".into(), |v| format!("{v:.2}x"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_align_and_render_as_markdown() {
        let mut table = Table::new(&["config", "mean"]);
        table.rows.push(vec!["1000x1".into(), "2.1".into()]);
        assert_eq!(
            table.markdown(),
            "| config | mean |\n| --- | --- |\n| 1000x1 | 2.1 |\n"
        );
        assert_eq!(table.aligned(), "config  mean\n1000x1  2.1\n");
        assert_eq!(num(Some(f64::NAN), 2), "n/a");
        assert_eq!(times(Some(3.456)), "3.46x");
    }
}
