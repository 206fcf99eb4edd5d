//! The headline table: per configuration the mean final distance with its 95% half-interval,
//! every seed's distance (failed runs marked), a run's mean wall time on the shared cluster and
//! its sequential equivalent; under it, the study's speed-up. report.md shows it as Markdown,
//! the terminal aligned.

use super::summary::{ConfigSummary, StudySummary};
use super::text::{Table, num, times};

pub fn table(summary: &StudySummary) -> Table {
    let mut table = Table::new(&[
        "config",
        "distance (m), mean ± 95%",
        "seeds (m)",
        "wall time (s)",
        "sequential (s)",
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
        num(config.mean_sequential_s, 1),
    ]
}

/// The study's speed-up in a sentence, and the workers that served it. It has no stated
/// bound: that would be the slots that served the study, which the store does not record.
pub fn cluster_line(summary: &StudySummary) -> String {
    let cluster = &summary.cluster;
    format!(
        "All {} runs: {:.1} s on the cluster, {}, for {:.1} s of episodes, a speed-up of {} \
         over one worker slot.",
        summary.configs.iter().map(|c| c.runs).sum::<usize>(),
        cluster.wall_s,
        served_by(summary.workers),
        cluster.sequential_s,
        times(cluster.speedup),
    )
}

/// How many workers served the study, in words.
pub fn served_by(workers: usize) -> String {
    match workers {
        0 => "evaluated by no worker".to_string(),
        1 => "evaluated by 1 worker".to_string(),
        n => format!("evaluated by {n} workers"),
    }
}
