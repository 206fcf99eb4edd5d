//! What deletions (`trot run delete`, `trot study delete`) and `trot backup` print: one line
//! per thing gone or written, for people (the exit code tells scripts whether it was done).

use std::fmt::Write;
use std::path::Path;
use trot_proto::{BackupSummary, DeleteResponse};

/// The runs, study and bundles a deletion removed.
pub fn deleted(deleted: &DeleteResponse) -> Result<String, std::fmt::Error> {
    let mut text = String::new();
    if deleted.study_id.is_empty() {
        for run in &deleted.run_ids {
            writeln!(text, "deleted run {run}")?;
        }
    } else {
        let runs = deleted.run_ids.len();
        writeln!(
            text,
            "deleted study {} and its {runs} run{}: {}",
            deleted.study_id,
            if runs == 1 { "" } else { "s" },
            deleted.run_ids.join(" ")
        )?;
    }
    for bundle in &deleted.bundles_removed {
        writeln!(text, "removed bundle {bundle}: no run uses it now")?;
    }
    Ok(text)
}

/// A backup written to `out` in `seconds`.
pub fn backed_up(summary: &BackupSummary, out: &Path, seconds: f64) -> String {
    format!(
        "backed up {} runs ({} bytes, sha256 {}) to {} in {seconds:.3} s\n",
        summary.runs,
        summary.size,
        summary.sha256,
        out.display()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_deletion_names_what_went() {
        let run = DeleteResponse {
            run_ids: vec!["r1".into()],
            study_id: String::new(),
            bundles_removed: vec!["ab".into()],
        };
        assert_eq!(
            deleted(&run).unwrap(),
            "deleted run r1\nremoved bundle ab: no run uses it now\n"
        );
        let study = DeleteResponse {
            run_ids: vec!["r1".into(), "r2".into()],
            study_id: "s".into(),
            bundles_removed: Vec::new(),
        };
        assert_eq!(
            deleted(&study).unwrap(),
            "deleted study s and its 2 runs: r1 r2\n"
        );
    }
}
