//! One module per command; [`run`] dispatches.

mod bench;
mod eval;
mod robot;

use crate::cli::{Command, RobotCommand};
use std::io::Write;
use std::path::Path;
use trot_worker::{RobotBundle, RobotModel};

pub fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Eval(args) => eval::run(&args),
        Command::Robot(RobotCommand::Show { robot, json }) => robot::show(&robot, json),
        Command::Bench(args) => bench::run(&args),
    }
}

/// Writes a command's output to stdout. A closed pipe (`trot ... | head`) ends the output
/// quietly instead of failing.
fn print(text: &str) -> anyhow::Result<()> {
    let mut stdout = std::io::stdout().lock();
    match stdout
        .write_all(text.as_bytes())
        .and_then(|()| stdout.flush())
    {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => Ok(other?),
    }
}

/// Loads a bundle and builds its simulation model.
fn load_model(path: &Path) -> anyhow::Result<(RobotBundle, RobotModel)> {
    let bundle = RobotBundle::load(path)?;
    let model = RobotModel::build(&bundle)?;
    Ok((bundle, model))
}
