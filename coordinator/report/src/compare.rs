//! The study set beside the paper's published figures ([`super::paper`]): configurations
//! matched to the paper's rows, and statements computed from both about shapes and ratios
//! (which configuration is best, how time grows), never about metres, since the simulator and
//! the robot differ.

use super::data::StudyKind;
use super::paper;
use super::stats::{Spread, mean};
use super::summary::{ConfigSummary, StudySummary};
use super::text::{Table, num, times};

pub struct Comparison {
    pub table: Table,
    pub statements: Vec<String>,
}

pub fn compare(summary: &StudySummary) -> Comparison {
    match summary.kind {
        StudyKind::Split => split(summary),
        StudyKind::Iterations => iterations(summary),
        StudyKind::Duration => duration(summary),
        StudyKind::Strategies => strategies(summary),
    }
}

/// Strategies beside the first (the hill-climber, the paper's, by default): the paper has no
/// figure of them, only its closing words that greedy climbing "is also prone to local optima"
/// and that adaptive mutation rates or hybrid methods might do better; so each is set beside
/// the first configuration seed by seed, with the paired difference's 95% interval.
fn strategies(summary: &StudySummary) -> Comparison {
    let first = &summary.configs[0];
    let interval = |s: &Spread| match s.ci95_half {
        Some(_) => {
            let (lo, hi) = s.ci95();
            format!("{:+.3} [{lo:+.3}, {hi:+.3}]", s.mean)
        }
        None => format!("{:+.3} (one pair)", s.mean),
    };
    let mut table = Table::new(&[
        "strategy",
        "distance (m), mean [95%]",
        &format!("minus {} (m), paired mean [95%]", first.label),
        "pairs",
    ]);
    let mut statements = Vec::new();
    for c in &summary.configs {
        let distance = c
            .final_fitness
            .as_ref()
            .map_or("all runs failed".into(), |s| {
                let (lo, hi) = s.ci95();
                format!("{:.3} [{lo:.3}, {hi:.3}]", s.mean)
            });
        let (paired, pairs) = match (&c.paired_vs_first, std::ptr::eq(c, first)) {
            (_, true) => ("(the reference)".to_string(), String::new()),
            (Some(d), false) => (interval(d), d.n.to_string()),
            (None, false) => ("no pair succeeded".to_string(), "0".into()),
        };
        table
            .rows
            .push(vec![c.label.clone(), distance, paired, pairs]);
        if let Some(d) = &c.paired_vs_first {
            let (lo, hi) = d.ci95();
            let verdict = match d.ci95_half {
                None => "one pair: no interval",
                Some(_) if lo > 0.0 => "farther, the interval excludes 0",
                Some(_) if hi < 0.0 => "shorter, the interval excludes 0",
                Some(_) => "no difference shown at 95%",
            };
            statements.push(format!(
                "{} against {}: {} m per paired seed ({verdict}).",
                c.label,
                first.label,
                interval(d)
            ));
        }
    }
    statements.insert(
        0,
        match summary.best() {
            Some(best) => format!(
                "Best strategy here by mean distance: {} ({:.3} m); order: {}.",
                best.label,
                best.mean_fitness(),
                ranking(
                    summary
                        .configs
                        .iter()
                        .map(|c| (c.label.as_str(), c.mean_fitness()))
                )
            ),
            None => "Every run failed: no strategy to rank.".into(),
        },
    );
    Comparison { table, statements }
}

/// Whether a ratio says "grows", "shrinks" or "stays flat" (within 10%).
fn trend(ratio: f64) -> i8 {
    if ratio > 1.1 {
        1
    } else if ratio < 1.0 / 1.1 {
        -1
    } else {
        0
    }
}

/// "agrees" when both ratios show the same trend.
fn verdict(here: Option<f64>, paper: f64) -> &'static str {
    match here.filter(|h| h.is_finite()) {
        Some(h) if trend(h) == trend(paper) => "agrees",
        Some(_) => "differs",
        None => "cannot tell",
    }
}

fn ratio_statement(what: &str, here: Option<f64>, paper: f64) -> String {
    format!(
        "{what}: here {}, paper {} ({}).",
        times(here),
        times(Some(paper)),
        verdict(here, paper)
    )
}

/// `value(last) / value(first)` over the configurations sorted by `key`, with the two keys.
fn end_ratio(
    configs: &[&ConfigSummary],
    key: impl Fn(&ConfigSummary) -> f64,
    value: impl Fn(&ConfigSummary) -> Option<f64>,
) -> Option<(f64, f64, f64)> {
    let first = configs.iter().min_by(|a, b| key(a).total_cmp(&key(b)))?;
    let last = configs.iter().max_by(|a, b| key(a).total_cmp(&key(b)))?;
    Some((key(first), key(last), value(last)? / value(first)?))
}

/// The paper's `value` at key `to` over its value at `from`, if it has both.
fn paper_ratio(from: f64, to: f64, value: impl Fn(f64) -> Option<f64>) -> Option<f64> {
    Some(value(to)? / value(from)?)
}

/// The table beside the paper: a row per configuration, its label then the cells `cells`
/// makes from it and the paper's row that `find` matches to it, under "config" and `header`;
/// and the configurations the paper has a row for.
fn beside<'a, P: Copy>(
    summary: &'a StudySummary,
    header: &[&str],
    find: impl Fn(&ConfigSummary) -> Option<P>,
    cells: impl Fn(&ConfigSummary, Option<P>) -> Vec<String>,
) -> (Table, Vec<&'a ConfigSummary>) {
    let mut table = Table::new(&[&["config"], header].concat());
    table.rows = summary
        .configs
        .iter()
        .map(|c| [vec![c.label.clone()], cells(c, find(c))].concat())
        .collect();
    let matched = summary
        .configs
        .iter()
        .filter(|c| find(c).is_some())
        .collect();
    (table, matched)
}

/// A value to order by, a missing one last.
fn lowest_if_none(value: Option<f64>) -> f64 {
    value.unwrap_or(f64::NEG_INFINITY)
}

/// The labels ordered by decreasing mean distance, joined with " > ".
fn ranking<'a>(entries: impl Iterator<Item = (&'a str, f64)>) -> String {
    let mut entries: Vec<_> = entries.filter(|(_, v)| v.is_finite()).collect();
    entries.sort_by(|a, b| b.1.total_cmp(&a.1));
    let labels: Vec<&str> = entries.iter().map(|(l, _)| *l).collect();
    labels.join(" > ")
}

/// The best configuration here beside the paper's (`paper_best` names it, `is_paper_best`
/// recognises a configuration of the same setting).
fn best_statement(
    summary: &StudySummary,
    paper_best: &str,
    is_paper_best: impl Fn(&ConfigSummary) -> bool,
) -> String {
    match summary.best() {
        Some(best) => format!(
            "Best configuration here: {} ({:.3} m); paper: {paper_best} ({}).",
            best.label,
            best.mean_fitness(),
            if is_paper_best(best) {
                "agrees"
            } else {
                "differs"
            }
        ),
        None => "Every run failed: no configuration to set beside the paper's best.".into(),
    }
}

fn split(summary: &StudySummary) -> Comparison {
    let paper_row = |c: &ConfigSummary| paper::SPLIT.iter().find(|p| p.candidates == c.candidates);
    let paper_label = |p: &paper::SplitRow| format!("{}x{}", p.iterations, p.candidates);
    let best_here = summary.best().map(|b| b.mean_fitness());
    let paper_best = paper::SPLIT
        .iter()
        .map(|p| p.best_m)
        .fold(f64::MIN, f64::max);
    let (table, matched) = beside(
        summary,
        &[
            "distance here / best here",
            "paper distance / paper best",
            "time per round here (s)",
            "paper time per iteration (s)",
        ],
        paper_row,
        |c, p| {
            vec![
                num(best_here.map(|b| c.mean_fitness() / b), 2),
                num(p.map(|p| p.best_m / paper_best), 2),
                num(c.mean_round_s, 3),
                num(p.map(|p| p.s_per_iteration), 3),
            ]
        },
    );

    let paper_best_row = paper::SPLIT
        .iter()
        .max_by(|a, b| a.best_m.total_cmp(&b.best_m))
        .expect("the paper has rows");
    let here_order = ranking(matched.iter().map(|c| (c.label.as_str(), c.mean_fitness())));
    let paper_labels: Vec<(String, f64)> = matched
        .iter()
        .filter_map(|c| paper_row(c).map(|p| (paper_label(p), p.best_m)))
        .collect();
    let paper_order = ranking(paper_labels.iter().map(|(l, v)| (l.as_str(), *v)));
    let mut statements = vec![
        best_statement(summary, &paper_label(paper_best_row), |c| {
            c.candidates == paper_best_row.candidates
        }),
        format!(
            "Order by mean distance here: {here_order}; paper (one run each): {paper_order} ({}).",
            if here_order == paper_order {
                "same order"
            } else {
                "different order"
            }
        ),
    ];
    let candidates = |c: &ConfigSummary| c.candidates as f64;
    let at = |m: f64| paper::SPLIT.iter().find(|p| p.candidates as f64 == m);
    if let Some((from, to, here)) = end_ratio(&matched, candidates, |c| c.mean_round_s)
        && let Some(paper) = paper_ratio(from, to, |m| at(m).map(|p| p.s_per_iteration))
    {
        statements.push(ratio_statement(
            &format!(
                "Time per round from {from} to {to} candidates (the paper evaluated them one after another, so its time grew with M; here a round's candidates run in parallel, but the study's runs share the cluster's slots side by side, so a run's round still takes time in proportion to its candidates, and the parallel speed-up shows in the study as a whole: {})",
                times(summary.cluster.speedup)
            ),
            Some(here),
            paper,
        ));
    }
    statements.push(evaluation_share(summary));
    let means: Vec<f64> = summary.configs.iter().map(|c| c.mean_fitness()).collect();
    let spread = Spread::of(
        &means
            .into_iter()
            .filter(|m| m.is_finite())
            .collect::<Vec<_>>(),
    );
    let paper_low = paper::SPLIT
        .iter()
        .map(|p| p.best_m)
        .fold(f64::MAX, f64::min);
    statements.push(format!(
        "Best over worst configuration's mean distance: here {}, paper {}.",
        times(spread.map(|s| s.max / s.min)),
        times(Some(paper_best / paper_low)),
    ));
    Comparison { table, statements }
}

/// The share of a round spent evaluating, here and in the paper.
fn evaluation_share(summary: &StudySummary) -> String {
    let phases: Vec<[f64; 4]> = summary
        .configs
        .iter()
        .filter_map(|c| c.mean_phase_s.map(|p| p.as_array()))
        .collect();
    let total: f64 = phases.iter().flatten().sum();
    let share = |k: usize| 100.0 * phases.iter().map(|p| p[k]).sum::<f64>() / total;
    let paper = 100.0 * paper::EVALUATION_S_PER_CANDIDATE
        / (paper::EVALUATION_S_PER_CANDIDATE + paper::MUTATION_S + paper::SELECTION_S);
    if total > 0.0 {
        format!(
            "Share of a round spent evaluating: here {:.2}% (waiting {:.2}%, mutation {:.4}%, selection {:.4}%); paper {paper:.2}%.",
            share(1),
            share(3),
            share(0),
            share(2)
        )
    } else {
        format!("No round times were recorded here; the paper spent {paper:.2}% evaluating.")
    }
}

fn iterations(summary: &StudySummary) -> Comparison {
    let paper_row = |c: &ConfigSummary| {
        paper::ITERATIONS
            .iter()
            .find(|p| p.iterations == c.evaluations)
    };
    let paper_mean = |p: &paper::IterationsRow| mean(p.best_m.iter().copied());
    let (table, matched) = beside(
        summary,
        &[
            "mean distance here (m)",
            "paper mean (m)",
            "paper runs (m)",
            "wall time here (s)",
            "paper wall time (s)",
        ],
        paper_row,
        |c, p| {
            vec![
                num(Some(c.mean_fitness()), 3),
                num(p.and_then(paper_mean), 3),
                p.map_or("-".into(), |p| format!("{:?}", p.best_m)),
                num(c.mean_wall_s, 1),
                num(p.and_then(|p| mean(p.wall_s.iter().copied())), 1),
            ]
        },
    );
    let paper_best = paper::ITERATIONS
        .iter()
        .max_by(|a, b| lowest_if_none(paper_mean(a)).total_cmp(&lowest_if_none(paper_mean(b))))
        .expect("the paper has rows");
    let mut statements = vec![best_statement(
        summary,
        &format!("{} evaluations", paper_best.iterations),
        |c| c.evaluations == paper_best.iterations,
    )];
    let budget = |c: &ConfigSummary| c.evaluations as f64;
    let at = |n: f64| paper::ITERATIONS.iter().find(|p| p.iterations as f64 == n);
    if let Some((from, to, here)) = end_ratio(&matched, budget, |c| {
        c.final_fitness.as_ref().map(|s| s.mean)
    }) && let Some(paper) = paper_ratio(from, to, |n| at(n).and_then(paper_mean))
    {
        statements.push(ratio_statement(
            &format!("Mean distance at {to} over {from} evaluations"),
            Some(here),
            paper,
        ));
    }
    let timed: Vec<&paper::IterationsRow> = paper::ITERATIONS
        .iter()
        .filter(|p| !p.wall_s.is_empty())
        .collect();
    let wall = |p: &paper::IterationsRow| mean(p.wall_s.iter().copied());
    if let (Some((from, to, here)), [a, .., b]) = (
        end_ratio(&matched, budget, |c| c.mean_wall_s),
        timed.as_slice(),
    ) {
        statements.push(format!(
            "Wall time at {to} over {from} evaluations: here {} for {} the evaluations; paper {} from {} to {} iterations for {} the iterations.",
            times(Some(here)),
            times(Some(to / from)),
            times(wall(b).zip(wall(a)).map(|(b, a)| b / a)),
            a.iterations,
            b.iterations,
            times(Some(b.iterations as f64 / a.iterations as f64)),
        ));
    }
    let monotone = |values: &[f64]| values.windows(2).all(|w| w[1] >= w[0]);
    let mut here: Vec<(u64, f64)> = summary
        .configs
        .iter()
        .map(|c| (c.evaluations, c.mean_fitness()))
        .filter(|(_, m)| m.is_finite())
        .collect();
    here.sort_by_key(|(n, _)| *n);
    let here_means: Vec<f64> = here.iter().map(|(_, m)| *m).collect();
    let paper_means: Vec<f64> = paper::ITERATIONS.iter().filter_map(paper_mean).collect();
    let yes_no = |b: bool| if b { "yes" } else { "no" };
    statements.push(format!(
        "Does the mean distance rise with every larger budget? Here: {}; paper: {}.",
        yes_no(monotone(&here_means)),
        yes_no(monotone(&paper_means))
    ));
    let variation =
        |spreads: Vec<Spread>| mean(spreads.iter().filter_map(|s| Some(s.std_dev? / s.mean)));
    let here_cv = variation(
        summary
            .configs
            .iter()
            .filter_map(|c| c.final_fitness.clone())
            .collect(),
    );
    let paper_cv = variation(
        paper::ITERATIONS
            .iter()
            .filter_map(|p| Spread::of(p.best_m))
            .collect(),
    );
    statements.push(format!(
        "Spread between seeds (standard deviation over mean, averaged over configurations): here {}, paper {}.",
        num(here_cv, 2),
        num(paper_cv, 2)
    ));
    Comparison { table, statements }
}

fn duration(summary: &StudySummary) -> Comparison {
    let paper_row = |c: &ConfigSummary| {
        paper::DURATION
            .iter()
            .find(|p| (p.duration_s - c.duration_s).abs() < 1e-9)
    };
    let speed = |c: &ConfigSummary| c.speed_m_per_s.as_ref().map(|s| s.mean);
    let (table, matched) = beside(
        summary,
        &[
            "speed here (m/s)",
            "paper speed (m/s)",
            "wall time here (s)",
            "paper wall time (s)",
        ],
        paper_row,
        |c, p| {
            vec![
                num(speed(c), 3),
                num(p.map(|p| p.speed_m_per_s), 3),
                num(c.mean_wall_s, 1),
                num(p.map(|p| p.wall_s), 1),
            ]
        },
    );
    let fastest = summary
        .configs
        .iter()
        .filter(|c| speed(c).is_some())
        .max_by(|a, b| lowest_if_none(speed(a)).total_cmp(&lowest_if_none(speed(b))));
    let paper_fastest = paper::DURATION
        .iter()
        .max_by(|a, b| a.speed_m_per_s.total_cmp(&b.speed_m_per_s))
        .expect("the paper has rows");
    let mut statements = vec![match fastest {
        Some(c) => format!(
            "Fastest walking here: {} ({:.3} m/s); paper: {} s ({:.3} m/s) ({}).",
            c.label,
            speed(c).unwrap_or_default(),
            paper_fastest.duration_s,
            paper_fastest.speed_m_per_s,
            if (c.duration_s - paper_fastest.duration_s).abs() < 1e-9 {
                "agrees"
            } else {
                "differs"
            }
        ),
        None => "Every run failed: no speed to set beside the paper's.".into(),
    }];
    let key = |c: &ConfigSummary| c.duration_s;
    let at = |d: f64| paper::DURATION.iter().find(|p| p.duration_s == d);
    if let Some((from, to, here)) = end_ratio(&matched, key, speed)
        && let Some(paper) = paper_ratio(from, to, |d| at(d).map(|p| p.speed_m_per_s))
    {
        statements.push(ratio_statement(
            &format!("Walking speed at {to} s over {from} s"),
            Some(here),
            paper,
        ));
    }
    if let Some((from, to, here)) = end_ratio(&matched, key, |c| c.mean_wall_s)
        && let Some(paper) = paper_ratio(from, to, |d| at(d).map(|p| p.wall_s))
    {
        let longer = times(Some(to / from));
        statements.push(ratio_statement(
            &format!("Wall time at {to} s over {from} s ({longer} the duration)"),
            Some(here),
            paper,
        ));
    }
    Comparison { table, statements }
}
