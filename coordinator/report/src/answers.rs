//! report.md's answers to the paper's two open questions: the plateau of an iterations study
//! ([`super::plateau`]) and the Pareto-efficient durations of an assessed duration study
//! ([`super::pareto`]), each a table and the sentence that states the answer with its interval.

use super::pareto::Pareto;
use super::plateau::{PER, Plateau};
use super::stats::Spread;
use super::summary::StudySummary;
use super::text::{Table, num};
use std::fmt::Write;

/// The paper's estimate of the Pareto-efficient duration (s): "around 20s or more".
pub const PAPER_PARETO_S: f64 = 20.0;

/// "1234 [1100, 1368]", or the mean alone for one value.
fn interval(s: &Spread, digits: usize) -> String {
    match s.ci95_half {
        Some(_) => {
            let (lo, hi) = s.ci95();
            format!("{:.digits$} [{lo:.digits$}, {hi:.digits$}]", s.mean)
        }
        None => format!("{:.digits$} (one seed)", s.mean),
    }
}

/// The plateau section of an iterations study, or nothing when no configuration has one.
pub fn plateau(summary: &StudySummary) -> String {
    let plateaus: Vec<(&str, &Plateau)> = summary
        .configs
        .iter()
        .filter_map(|c| Some((c.label.as_str(), c.plateau.as_ref()?)))
        .collect();
    let Some((_, first)) = plateaus.first() else {
        return String::new();
    };
    let mut md = format!(
        "## The plateau\n\n\
         The paper expects distance to slow towards a plateau with iterations and says more \
         testing is needed to see it. Each seed's best-so-far curve is fitted by least squares \
         with a saturating exponential, distance = a - b exp(-n / tau) over evaluations n; its \
         plateau is where the fitted gain per {PER} evaluations falls below {:.1}% of the \
         seed's final distance (`--plateau-threshold`). The plateau is the mean over the seeds \
         that reached it within their budget, with the 95% Student t interval; a longer \
         budget's runs hold every shorter budget's curve of the same seed, so the largest \
         budget is the one to read.\n\n",
        100.0 * first.threshold
    );
    let mut table = Table::new(&[
        "config",
        "plateau (evaluations), mean [95%]",
        "seeds reaching it",
        "fitted asymptote (m), mean [95%]",
        &format!("gain over the last {PER} evaluations (m), mean [95%]"),
        "fit R², mean",
    ]);
    for (label, p) in &plateaus {
        let (reached, fitted) = p.reached();
        let r2 = p.seeds.iter().map(|s| s.fit.r2).sum::<f64>() / p.seeds.len() as f64;
        table.rows.push(vec![
            label.to_string(),
            p.evaluations
                .as_ref()
                .map_or("not within the budget".into(), |s| interval(s, 0)),
            format!("{reached} of {fitted}"),
            p.asymptote_m
                .as_ref()
                .map_or("n/a".into(), |s| interval(s, 3)),
            p.last_thousand_gain_m
                .as_ref()
                .map_or("budget under 1000".into(), |s| interval(s, 3)),
            num(Some(r2), 3),
        ]);
    }
    md += &table.markdown();
    let (label, longest) = plateaus
        .iter()
        .max_by_key(|(_, p)| p.budget)
        .expect("at least one plateau");
    let (reached, fitted) = longest.reached();
    let _ = writeln!(
        md,
        "\n{}\n",
        match &longest.evaluations {
            Some(at) => format!(
                "**Plateau** ({label}, the largest budget): improvement per {PER} evaluations \
                 falls below {:.1}% of the final distance at {} evaluations (mean [95%] over the \
                 {reached} of {fitted} seeds that reached it within {} evaluations).",
                100.0 * longest.threshold,
                interval(at, 0),
                longest.budget
            ),
            None => format!(
                "**No plateau within {} evaluations** ({label}): no seed's fitted improvement \
                 per {PER} evaluations fell below {:.1}% of its final distance within its budget.",
                longest.budget,
                100.0 * longest.threshold
            ),
        }
    );
    md
}

/// The Pareto section of an assessed duration study, or nothing without an assessment.
pub fn pareto(summary: &StudySummary) -> String {
    let Some(pareto) = &summary.pareto else {
        return String::new();
    };
    let starts = match pareto.starts {
        Some(s) => format!(
            " from {} perturbed starts (each turned by up to {} degrees and moved by up to {} m \
             along x and y; its distance is their mean)",
            s.count, s.yaw_deg, s.offset_m
        ),
        None => String::new(),
    };
    let mut md = format!(
        "## The Pareto duration\n\n\
         The paper estimates the Pareto-efficient duration at \"around 20s or more\" and says \
         more testing is needed. Each run's best gait was assessed on a {} s window{starts} \
         after training; each configuration is set by its long-window speed (higher is better) \
         against its training compute, the CPU seconds its episodes took (lower is better), \
         both means over its seeds with the 95% Student t interval. A configuration is \
         efficient when no other is at least as fast for at most its compute.\n\n",
        pareto.assessment_s
    );
    let mut table = Table::new(&[
        "config",
        "training-window speed (m/s)",
        &format!("{} s-window speed (m/s), mean [95%]", pareto.assessment_s),
        "training CPU (s), mean [95%]",
        "efficient",
    ]);
    for point in &pareto.points {
        let training = summary
            .configs
            .iter()
            .find(|c| c.label == point.label)
            .and_then(|c| c.speed_m_per_s.as_ref().map(|s| s.mean));
        table.rows.push(vec![
            point.label.clone(),
            num(training, 3),
            interval(&point.speed_m_per_s, 3),
            interval(&point.cpu_s, 1),
            if point.efficient { "yes" } else { "no" }.into(),
        ]);
    }
    md += &table.markdown();
    let _ = writeln!(md, "\n{}\n", statement(pareto));
    md
}

/// The efficient durations named, and the verdict beside the paper's estimate.
fn statement(pareto: &Pareto) -> String {
    let front: Vec<String> = pareto.front().iter().map(|p| p.label.clone()).collect();
    let (Some(fastest), Some(enough)) = (pareto.fastest(), pareto.enough()) else {
        return "No run was assessed: no front.".into();
    };
    let verdict = if enough.duration_s >= PAPER_PARETO_S {
        "agrees: no shorter window trains gaits as fast"
    } else {
        "differs: a shorter window already trains gaits that walk as fast, within the interval"
    };
    format!(
        "**Efficient durations**: {} (cheapest first). The fastest gaits on the long window come \
         from {} ({} m/s); the shortest training whose mean lies within that interval is {} \
         ({} m/s for {} CPU s). Paper's estimate: around {PAPER_PARETO_S} s or more ({verdict}).",
        front.join(", "),
        fastest.label,
        interval(&fastest.speed_m_per_s, 3),
        enough.label,
        num(Some(enough.speed_m_per_s.mean), 3),
        num(Some(enough.cpu_s.mean), 1),
    )
}
