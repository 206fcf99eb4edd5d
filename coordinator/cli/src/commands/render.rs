//! `trot render`: simulate one gait and draw how it walks: the filmstrip (the paper's figure
//! 2) and every joint's commanded and measured angle, as SVG and PNG, with the recorded trace
//! as JSON beside them.

use crate::cli::RenderArgs;
use std::fmt::Write;
use trot_report::{draw_trace, folder::Staging};

pub fn run(args: &RenderArgs) -> anyhow::Result<()> {
    let (_, model) = super::load_model(&args.robot.robot)?;
    let gait = super::read_gait(&args.gait)?;
    // Refuse an existing --out before spending the simulation on it.
    let staging = Staging::new(&args.out, args.force)?;
    let trace = trot_worker::trace::record(
        &model,
        &gait,
        &args.episode.settings(),
        &Default::default(),
        args.frames,
        args.samples_per_second,
    )?;
    let drawn = draw_trace(&trace, staging.path())?;
    let json = staging.path().join("trace.json");
    std::fs::write(&json, serde_json::to_string(&trace)? + "\n")?;
    let out = staging.finish()?;

    let mut text = format!(
        "{} walked {:.4} m in {} s; drawn in {}:\n",
        trace.robot,
        trace.fitness,
        args.episode.duration,
        out.display()
    );
    for plot in &drawn {
        writeln!(
            text,
            "  {}.svg, {}.png  {}",
            plot.name, plot.name, plot.title
        )?;
    }
    text += "  trace.json  the recorded trace\n";
    super::print(&text)
}
