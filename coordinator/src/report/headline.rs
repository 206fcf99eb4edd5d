//! The headline table: per configuration the mean final distance with its 95% half-interval,
//! every seed's distance (failed runs marked), the mean wall time and the speed-up over the
//! sequential equivalent. report.md shows it as Markdown, the terminal aligned.

use super::summary::{ConfigSummary, StudySummary};
use super::text::{Table, num, times};

pub fn table(summary: &StudySummary) -> Table {
    let mut table = Table::new(&[
        "config",
        "distance (m), mean ± 95%",
        "seeds (m)",
        "wall time (s)",
        "speed-up",
    ]);
    table.rows = summary.configs.iter().map(row).collect();
    table
}

fn row(config: &ConfigSummary) -> Vec<String> {
    let distance = match &config.final_fitness {
        None => "all runs failed".to_string(),
        Some(s) => match s.ci95_half {
            Some(half) => format!("{:.3} ± {half:.3}", s.mean),
            None => format!("{:.3} (one run)", s.mean),
        },
    };
    let seeds: Vec<String> = config
        .seeds
        .iter()
        .map(|s| {
            s.final_fitness
                .map_or("failed".into(), |f| format!("{f:.3}"))
        })
        .collect();
    vec![
        config.label.clone(),
        distance,
        seeds.join(", "),
        num(config.mean_wall_s, 1),
        times(config.speedup),
    ]
}
