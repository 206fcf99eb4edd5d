//! report.md: the headline table, the phase times, the plots that were drawn (PNG embedded,
//! SVG linked), the best run's filmstrip if given (saying what it is: a rapier replay, the
//! scored walk itself only where rapier scored it and this machine reproduces it), the answers
//! to the paper's open questions ([`super::answers`]: the plateau, the Pareto duration) and the
//! comparison with the paper.

use super::answers;
use super::chart::Plot;
use super::compare::compare;
use super::data::{Film, PHASES, StudyKind};
use super::headline;
use super::summary::StudySummary;
use super::text::{Table, num};
use std::fmt::Write;

/// report.md of `summary`, with its `plots` and, if given, the best gait's film and its plots.
pub fn report(summary: &StudySummary, plots: &[Plot], film: Option<(&Film, &[Plot])>) -> String {
    let mut md = String::new();
    let runs: usize = summary.configs.iter().map(|c| c.runs).sum();
    // Writing to a String cannot fail.
    let _ = writeln!(
        md,
        "# Study {}\n\nStudy `{}`, a {} study of robot `{}`: {} configurations, {runs} runs, \
         {}.\n",
        summary.name,
        summary.id,
        kind_name(summary.kind),
        summary.robot,
        summary.configs.len(),
        headline::served_by(summary.workers),
    );
    md += "## Results\n\n";
    md += &headline::table(summary).markdown();
    md += "\nDistance: the forward distance of each run's best gait, mean over the seeds that \
           succeeded, ± the half-width of the 95% Student t interval of the mean (none with a \
           single run). Wall time: mean wall time of a run on the cluster, which its runs share side \
           by side (so it includes turns behind the other runs). Sequential: a run's summed \
           episode times, what one worker would have needed.\n\n";
    md += &headline::cluster_line(summary);
    md += "\n";
    md += &failures(summary);
    md += "\n";
    md += &answers::plateau(summary);
    md += &answers::pareto(summary);

    md += "\n## Time per round by phase\n\n";
    let mut phases = Table::new(&[
        "config",
        "mutation (s)",
        "evaluation (s)",
        "selection (s)",
        "waiting (s)",
        "round wall time (s)",
    ]);
    for c in &summary.configs {
        let mut row = vec![c.label.clone()];
        let times = c.mean_phase_s.map(|p| p.as_array());
        row.extend((0..PHASES.len()).map(|k| num(times.map(|t| t[k]), 6)));
        row.push(num(c.mean_round_s, 4));
        phases.rows.push(row);
    }
    md += &phases.markdown();

    md += "\n## Plots\n\n";
    let names: Vec<String> = plots.iter().map(|p| format!("`{}`", p.name)).collect();
    let _ = writeln!(
        md,
        "Drawn for this {} study, each as PNG and SVG in `plots/`: {}.{}\n",
        kind_name(summary.kind),
        names.join(", "),
        if summary.kind == StudyKind::Duration {
            ""
        } else {
            " (Walking speed and compute time against duration are drawn for duration studies only.)"
        }
    );
    embed(&mut md, plots);
    if let Some((film, drawn)) = film {
        md += "## The best run's gait\n\n";
        md += &film_caption(summary, film);
        embed(&mut md, drawn);
    }

    md += &match summary.kind {
        StudyKind::Strategies => "## Strategies, seed by seed\n\n\
             The paper has no figure of other strategies: it ends saying that greedy climbing \
             \"is also prone to local optima\" and that adaptive mutation rates or hybrid \
             methods might do better. Each strategy ran at the same budget from the same seeds \
             (so from the same initial gait) as the first; the paired difference is its final \
             distance minus the first's for the same seed, with the 95% Student t interval of \
             the mean difference.\n\n"
            .to_string(),
        _ => format!("## Beside the paper\n\n{}\n\n", setting(summary)),
    };
    let comparison = compare(summary);
    md += &comparison.table.markdown();
    md += "\n";
    for statement in &comparison.statements {
        let _ = writeln!(md, "- {statement}");
    }
    md += "\n## Files\n\n\
           - `runs.csv`: one row per run.\n\
           - `rounds.csv`: one row per round of every run.\n\
           - `summary.json`: the statistics above, per configuration.\n";
    md
}

/// The robot the paper's figures were measured on, by its robot.toml's name.
const PAPER_ROBOT: &str = "urdf-assembly";

/// The simulator the study's runs require, if they name one.
fn simulator(summary: &StudySummary) -> Option<&str> {
    summary
        .requires
        .iter()
        .find_map(|r| r.strip_prefix("simulator="))
}

/// Where the study's runs were evaluated, as a phrase: "in PyBullet", "in rapier", "on workers
/// offering ...".
fn evaluated(summary: &StudySummary) -> String {
    match simulator(summary) {
        Some("pybullet") => "in PyBullet".to_string(),
        Some(other) => format!("in {other}"),
        None if summary.requires.is_empty() => "in rapier".to_string(),
        None => format!("on workers offering {}", summary.requires.join(", ")),
    }
}

/// What the best gait's pictures are: always a rapier replay on the machine writing the report,
/// which is the walk that was scored only where rapier scored it and this machine reproduces it
/// bit for bit.
fn film_caption(summary: &StudySummary, film: &Film) -> String {
    let (run, here, scored) = (&film.run_id, film.trace.fitness, film.scored_fitness);
    if !film.scored_in_rapier {
        return format!(
            "Run `{run}`'s best gait, replayed on the machine that wrote this report: a rapier \
             replay of a gait scored {}, so its distance differs ({here:.3} m here, {scored:.3} m \
             scored) and the pictures show how rapier's physics plays the gait, not the walk \
             that was scored.\n\n",
            evaluated(summary)
        );
    }
    if here.to_bits() == scored.to_bits() {
        format!(
            "Run `{run}`'s best gait, replayed in rapier exactly as it was scored: it walks \
             {here:.3} m, bit for bit the distance it scored.\n\n"
        )
    } else {
        format!(
            "Run `{run}`'s best gait, replayed in rapier on the machine that wrote this report, \
             walks {here:.3} m, not the {scored:.3} m it scored: this machine's build does not \
             reproduce the workers' episodes bit for bit, so the pictures show a walk close to \
             the scored one, not that walk.\n\n"
        )
    }
}

/// Where the study ran beside where the paper's figures were measured, and so what the
/// comparison can say.
fn setting(summary: &StudySummary) -> String {
    let simulator = simulator(summary);
    let paper_robot = summary.robot == PAPER_ROBOT;
    let robot = if paper_robot {
        "the paper's robot".to_string()
    } else {
        format!("robot `{}`", summary.robot)
    };
    let caveat = if paper_robot && simulator == Some("pybullet") {
        "The same simulator and robot, but trot's protocol (its mutation rule and scale, \
         episode settings and budget as this study set them): compare shapes and ratios first, \
         metres only with care."
    } else {
        "So the comparison is of shapes and ratios, not metres."
    };
    format!(
        "The paper's figures were measured in PyBullet on its own robot, with candidates \
         evaluated one after another; this study ran {} on {robot}, with candidates in \
         parallel. {caveat}",
        evaluated(summary)
    )
}

fn kind_name(kind: StudyKind) -> &'static str {
    match kind {
        StudyKind::Split => "split (iterations x candidates)",
        StudyKind::Iterations => "iterations",
        StudyKind::Duration => "duration",
        StudyKind::Strategies => "strategies",
    }
}

fn failures(summary: &StudySummary) -> String {
    let failed: Vec<String> = summary
        .failures()
        .map(|(config, id)| format!("`{id}` ({config})"))
        .collect();
    if failed.is_empty() {
        return String::new();
    }
    format!(
        "\nFailed runs (no distance), left out of every statistic: {}.\n",
        failed.join(", ")
    )
}

fn embed(md: &mut String, plots: &[Plot]) {
    for plot in plots {
        let _ = writeln!(
            md,
            "### {}\n\n![{}](plots/{}.png)\n\n[SVG](plots/{}.svg)\n",
            plot.title, plot.title, plot.name, plot.name
        );
    }
}
