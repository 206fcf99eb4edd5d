//! A robust run's conditions: the K terrain seeds and start perturbations every candidate of a
//! round is evaluated under (docs/physics.md, "Terrains and robust fitness").
//!
//! They depend on nothing but the run's seed, its robustness, its terrain and the round: round
//! `r` draws them from its own stream `(r << 32) | (2^31 + 1)` of the run's seed
//! ([`climb::conditions_stream`]), four numbers a condition in condition order (the terrain
//! seed, then the yaw, x and y offsets, each uniform in its `[-max, max]`, exactly 0 when its
//! max is). So every candidate of a round, its champion re-evaluations included, gets the same
//! K conditions (common random numbers: the round's comparisons are paired), each round gets
//! new ones, and a resumed run issues a round the conditions the uninterrupted one did.
//!
//! A run with neither robustness nor a rough terrain issues no conditions: its tasks are the
//! one episode from the usual start, as before. A rough terrain without robustness is one
//! condition a round (a new heightfield each round, the usual start).
//!
//! A replay of a run's best gait (the dashboard's, a study report's filmstrip) plays it in
//! [`scene_of_best`]: on the run's terrain, under the first condition of the round that found
//! it, which is the episode that scored it.

use crate::search::climb;
use rand::RngExt;
use trot_proto::{self as proto, RunSpec, TerrainKind};
use trot_worker::EpisodeSettings;
use trot_worker::terrain::{Condition, Scene, TerrainError};
use trot_worker::wire::settings_and_terrain;

/// The conditions of round `round` of a run of (checked, resolved) `spec`.
pub fn of_round(spec: &RunSpec, round: u32) -> Vec<proto::Condition> {
    let rough = spec
        .settings
        .and_then(|s| s.terrain)
        .is_some_and(|t| t.kind() == TerrainKind::Rough);
    let robustness = match spec.robustness {
        Some(robustness) => robustness,
        None if rough => proto::Robustness {
            conditions: 1,
            ..Default::default()
        },
        None => return Vec::new(),
    };
    let mut rng = climb::rng(spec.seed(), climb::conditions_stream(round));
    (0..robustness.conditions.max(1))
        .map(|_| {
            let terrain_seed: u64 = rng.random();
            let mut within = |max: f64| {
                let u: f64 = rng.random();
                if max == 0.0 {
                    0.0
                } else {
                    (2.0 * u - 1.0) * max
                }
            };
            proto::Condition {
                terrain_seed,
                yaw_deg: within(robustness.yaw_deg),
                offset_x_m: within(robustness.offset_m),
                offset_y_m: within(robustness.offset_m),
            }
        })
        .collect()
}

/// The settings and the scene of the first episode that scored `run`'s best gait: the run's
/// terrain and condition 0 of the last round that improved (the round that found the gait;
/// round 0 if none did). `run` is whole, its rounds included (GetRun's, not a summary's). A
/// replay there walks that episode's distance bit for bit, which is the run's best fitness for
/// a run of one condition a round whose champion is not re-evaluated (else a mean of several).
pub fn scene_of_best(run: &proto::Run) -> Result<(EpisodeSettings, Scene), TerrainError> {
    let spec = run.spec.clone().unwrap_or_default();
    let (settings, terrain) = settings_and_terrain(&spec.settings.unwrap_or_default())?;
    let found = run.rounds.iter().rev().find(|r| r.improved);
    let conditions = of_round(&spec, found.map_or(0, |r| r.round));
    let condition = conditions.first().map(Condition::from).unwrap_or_default();
    Ok((settings, Scene { terrain, condition }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robust(seed: u64) -> RunSpec {
        RunSpec {
            seed: Some(seed),
            robustness: Some(proto::Robustness {
                conditions: 3,
                yaw_deg: 10.0,
                offset_m: 0.2,
            }),
            ..Default::default()
        }
    }

    #[test]
    fn a_round_s_conditions_derive_from_the_seed_and_the_round_alone() {
        let spec = robust(5);
        let round = of_round(&spec, 4);
        assert_eq!(round.len(), 3);
        assert_eq!(
            round,
            of_round(&spec.clone(), 4),
            "the same for every candidate"
        );
        assert_ne!(round, of_round(&spec, 5), "new conditions each round");
        assert_ne!(round, of_round(&robust(6), 4), "another seed, others");
        for c in &round {
            assert!(c.yaw_deg.abs() <= 10.0 && c.yaw_deg != 0.0);
            assert!(c.offset_x_m.abs() <= 0.2 && c.offset_y_m.abs() <= 0.2);
        }
        let seeds: std::collections::BTreeSet<_> = round.iter().map(|c| c.terrain_seed).collect();
        assert_eq!(seeds.len(), 3, "each condition its own heightfield");
    }

    #[test]
    fn the_best_gait_is_replayed_under_the_first_condition_of_the_round_that_found_it() {
        let spec = RunSpec {
            settings: Some(proto::EpisodeSettings {
                duration: 2.0,
                terrain: Some(proto::Terrain {
                    kind: TerrainKind::Slope.into(),
                    slope_deg: 5.0,
                    ..Default::default()
                }),
                ..Default::default()
            }),
            ..robust(5)
        };
        let round = |round, improved| proto::RoundRecord {
            round,
            improved,
            ..Default::default()
        };
        let run = proto::Run {
            spec: Some(spec.clone()),
            rounds: vec![
                round(0, true),
                round(1, false),
                round(2, true),
                round(3, false),
            ],
            ..Default::default()
        };
        let (settings, scene) = scene_of_best(&run).unwrap();
        assert_eq!(settings.duration, 2.0);
        assert_eq!(
            scene.terrain,
            trot_worker::terrain::Terrain::Slope { degrees: 5.0 }
        );
        assert_eq!(scene.condition, Condition::from(&of_round(&spec, 2)[0]));
        assert_ne!(of_round(&spec, 2)[0], of_round(&spec, 3)[0]);
    }

    #[test]
    fn a_run_without_robustness_issues_no_conditions_but_a_rough_one_issues_one() {
        assert!(of_round(&RunSpec::default(), 1).is_empty());
        let rough = RunSpec {
            settings: Some(proto::EpisodeSettings {
                terrain: Some(proto::Terrain {
                    kind: TerrainKind::Rough.into(),
                    roughness_m: 0.03,
                    ..Default::default()
                }),
                ..Default::default()
            }),
            ..Default::default()
        };
        let round = of_round(&rough, 1);
        assert_eq!(round.len(), 1);
        assert_eq!(
            (round[0].yaw_deg, round[0].offset_x_m, round[0].offset_y_m),
            (0.0, 0.0, 0.0)
        );
        assert_ne!(round, of_round(&rough, 2));
    }
}
