//! `trot eval`: simulate one gait and print the fitness and the metrics, on the flat plane or
//! the `--terrain` given (a rough one from seed 0), from the usual start.

use crate::cli::EvalArgs;
use crate::views::eval::EvalView;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use trot_worker::robust::run_conditions;

pub fn run(args: &EvalArgs) -> anyhow::Result<()> {
    let (_, model) = super::load_model(&args.robot.robot)?;
    let (gait, origin) = match &args.gait {
        Some(path) => (super::read_gait(path)?, format!("{}", path.display())),
        None => (
            model
                .bounds
                .sample(&mut ChaCha8Rng::seed_from_u64(args.seed)),
            format!("random, seed {}", args.seed),
        ),
    };
    let settings = args.episode.settings();
    let outcome = run_conditions(&model, &gait, &settings, args.terrain.terrain, &[], None)?;
    let view = EvalView {
        robot: &model.name,
        gait: &gait,
        settings: &settings,
        outcome: &outcome,
        driven_joints: model.motors.len(),
        origin,
    };
    super::print_json_or_text(args.json, || &view, || view.text())
}
