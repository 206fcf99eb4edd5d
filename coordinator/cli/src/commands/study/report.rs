//! A finished study's report: whether the study can have one, where it goes, and writing it:
//! every run's status fetched from the coordinator (and, for an assessed duration study, its
//! best gait's long-window distance, [`super::assess`]), turned into the report's data, with
//! the filmstrip of the study's best gait when the robot at hand is the study's own: a rapier
//! replay on the run's terrain under the condition that scored it, which report.md describes
//! (the scored walk itself, or a replay of a gait another simulator scored).

use super::assess::assess;
use crate::cli::{ReportOut, RobotArg};
use crate::commands::client::Client;
use crate::exit::InvalidInput;
use crate::views::study::kind_name;
use std::path::{Path, PathBuf};
use trot_coordinator::search::conditions::scene_of_best;
use trot_coordinator::spec::bit_identical;
use trot_proto::states::{has_ended, state_name};
use trot_proto::{self as proto, RunState, StudyKind};
use trot_report::{ConfigData, Film, RoundData, RunData, StudyData};
use trot_worker::terrain::Scene;
use trot_worker::{EpisodeSettings, Gait, PackedBundle, RobotBundle, RobotModel};

/// Where local clusters keep their store, and reports go by default.
pub const RESULTS: &str = "trot-results";

/// Every run has ended and none was cancelled, so each ran its budget or failed: the
/// report's statistics mean what they say.
pub fn reportable(study: &proto::Study) -> bool {
    has_ended(study.state()) && !study.runs.iter().any(|r| r.state() == RunState::Cancelled)
}

/// Refuses `out` if it exists, unless `force`.
pub fn refuse_existing(out: &Path, force: bool) -> Result<(), InvalidInput> {
    if out.exists() && !force {
        return Err(InvalidInput(format!(
            "{} exists: choose another --out, or add --force to replace it",
            out.display()
        )));
    }
    Ok(())
}

/// The report's folder: `--out`, or one named after the study under `RESULTS`; refused if it
/// exists, unless `--force`.
pub fn report_folder(out: &ReportOut, study: &proto::Study) -> Result<PathBuf, InvalidInput> {
    let kind = study
        .spec
        .as_ref()
        .map_or(StudyKind::Unspecified, |s| s.kind());
    let folder = out
        .out
        .clone()
        .unwrap_or_else(|| Path::new(RESULTS).join(format!("{}-{}", kind_name(kind), study.id)));
    refuse_existing(&folder, out.force)?;
    Ok(folder)
}

/// Fetches the study's runs, writes the report into `out`, and returns what to print: the
/// headline table and where the report is.
pub async fn write(
    client: &mut Client,
    study: &proto::Study,
    folder: &Path,
    out: &ReportOut,
    robot: &RobotArg,
) -> anyhow::Result<String> {
    let (mut data, best) = gather(client, study).await?;
    data.plateau_threshold = out.plateau_threshold;
    let film = match best {
        Some(best) => film(study, &best, robot)?,
        None => None,
    };
    let written = trot_report::write(&data, folder, out.force, film.as_ref());
    let summary = written.map_err(|e| match e {
        trot_report::ReportError::Exists(_) => anyhow::Error::new(InvalidInput(e.to_string())),
        other => other.into(),
    })?;
    Ok(format!(
        "{}\nreport: {}\n",
        summary.table,
        summary.report.display()
    ))
}

/// The study's best run: its id, fitness and best gait, the episode settings and the scene that
/// scored it, and whether rapier scored it.
struct Best {
    run_id: String,
    fitness: f64,
    gait: Gait,
    settings: EpisodeSettings,
    scene: Scene,
    scored_in_rapier: bool,
}

/// The report's data from every run of `study`, and its best run.
async fn gather(
    client: &mut Client,
    study: &proto::Study,
) -> anyhow::Result<(StudyData, Option<Best>)> {
    let spec = study.spec.clone().unwrap_or_default();
    let mut configs: Vec<ConfigData> = spec
        .configs
        .iter()
        .map(|c| ConfigData {
            label: c.label.clone(),
            evaluations: c.evaluations,
            candidates: c.candidates,
            duration_s: c.duration,
            runs: Vec::new(),
        })
        .collect();
    let mut best: Option<Best> = None;
    let mut runs = Vec::new();
    for member in &study.runs {
        let run = client
            .get_run(proto::GetRunRequest {
                id: member.run_id.clone(),
            })
            .await?
            .into_inner();
        runs.push(run);
    }
    let assessed = assess(client, study, &runs).await?;
    for (member, run) in study.runs.iter().zip(runs) {
        let config = configs
            .get_mut(member.config as usize)
            .ok_or_else(|| anyhow::anyhow!("run {} has no configuration", run.id))?;
        let mut data = run_data(&run, member.seed_index);
        data.assessed_fitness = assessed.get(&run.id).copied();
        config.runs.push(data);
        let better = best
            .as_ref()
            .is_none_or(|b: &Best| run.best_fitness > b.fitness);
        if let (true, Some(gait), Some(spec)) = (better, &run.best_gait, &run.spec)
            && run.best_fitness.is_finite()
        {
            let (settings, scene) = scene_of_best(&run)?;
            best = Some(Best {
                run_id: run.id.clone(),
                fitness: run.best_fitness,
                gait: gait.clone().into(),
                settings,
                scene,
                scored_in_rapier: bit_identical(spec),
            });
        }
    }
    let requires = spec.base.as_ref().map_or(&[][..], |b| &b.requires[..]);
    let data = StudyData {
        id: study.id.clone(),
        name: spec.name.clone(),
        kind: match spec.kind() {
            StudyKind::Iterations => trot_report::StudyKind::Iterations,
            StudyKind::Duration => trot_report::StudyKind::Duration,
            StudyKind::Strategies => trot_report::StudyKind::Strategies,
            StudyKind::Split | StudyKind::Unspecified => trot_report::StudyKind::Split,
        },
        requires: requires.to_vec(),
        robot: spec.base.map(|b| b.robot).unwrap_or_default(),
        configs,
        assessment_s: spec.assessment.map(|a| a.duration),
        assessment_starts: spec.assessment.and_then(|a| a.starts).map(|s| {
            trot_report::AssessmentStarts {
                count: s.conditions.max(1),
                yaw_deg: s.yaw_deg,
                offset_m: s.offset_m,
            }
        }),
        plateau_threshold: trot_report::plateau::DEFAULT_THRESHOLD,
    };
    Ok((data, best))
}

/// Frames in the filmstrip of the best gait, and joint-angle samples per second.
const FRAMES: usize = 8;
const SAMPLES_PER_SECOND: f64 = 60.0;

/// The best run's gait replayed on `robot` if it is the study's own robot (same bundle hash);
/// else None, and a note saying why.
fn film(study: &proto::Study, best: &Best, robot: &RobotArg) -> anyhow::Result<Option<Film>> {
    let bundle = RobotBundle::load(&robot.robot)?;
    if PackedBundle::pack(&bundle)?.hash() != study.bundle_hash {
        eprintln!(
            "note: no filmstrip: {} is not the robot study {} ran (pass it with --robot)",
            robot.robot.display(),
            study.id
        );
        return Ok(None);
    }
    let model = RobotModel::build(&bundle)?;
    let trace = trot_worker::trace::record(
        &model,
        &best.gait,
        &best.settings,
        &best.scene,
        FRAMES,
        SAMPLES_PER_SECOND,
    )?;
    if best.scored_in_rapier && trace.fitness != best.fitness {
        eprintln!(
            "warning: run {}'s best gait replays to {} m here, not the {} m it scored: this \
             machine does not reproduce the workers' simulation (report.md says so)",
            best.run_id, trace.fitness, best.fitness
        );
    }
    Ok(Some(Film {
        trace,
        run_id: best.run_id.clone(),
        scored_fitness: best.fitness,
        scored_in_rapier: best.scored_in_rapier,
    }))
}

fn run_data(run: &proto::Run, seed_index: u32) -> RunData {
    let candidates = u64::from(run.spec.as_ref().map_or(1, |s| s.candidates));
    let rounds: Vec<RoundData> = run
        .rounds
        .iter()
        .map(|r| {
            let t = r.times.unwrap_or_default();
            RoundData {
                round: r.round,
                evaluations: 1 + u64::from(r.round) * candidates,
                best_so_far: r.best_fitness,
                mutation_s: t.mutation,
                evaluation_s: t.evaluation,
                selection_s: t.selection,
                waiting_s: t.waiting,
                wall_s: t.wall,
            }
        })
        .collect();
    let times = run.rounds.iter().filter_map(|r| r.times);
    RunData {
        run_id: run.id.clone(),
        seed_index,
        seed: run.spec.as_ref().map_or(0, |s| s.seed()),
        state: state_name(run.state()).to_string(),
        final_fitness: run.best_fitness,
        wall_s: times.clone().map(|t| t.wall).sum(),
        episode_s: times.map(|t| t.episodes).sum(),
        rounds,
        assessed_fitness: None,
        // From the store: the workers of its evaluations, whoever is connected now.
        workers: run.workers.clone(),
    }
}
