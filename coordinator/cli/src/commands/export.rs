//! `trot export`: a gait as a table of servo angles for a microcontroller
//! ([`trot_worker::playback`] makes the table: safety envelope, ramp-in, one period, joint limits
//! applied), written as CSV, JSON or a C array (docs/export.md shows how to play each back).

use crate::cli::{ExportArgs, ExportFormat};
use std::fmt::Write;
use trot_worker::RobotBundle;
use trot_worker::playback::{Playback, playback};

pub fn run(args: &ExportArgs) -> anyhow::Result<()> {
    let robot = RobotBundle::load(&args.robot.robot)?;
    let gait = super::read_gait(&args.gait)?;
    let table = playback(&robot, &gait, args.hz, args.ramp_in)?;
    let text = match args.format {
        ExportFormat::Csv => csv(&table)?,
        ExportFormat::Json => json(&robot.name, &table)?,
        ExportFormat::CArray => c_array(&robot.name, &table)?,
    };
    if let Some(applied) = &table.envelope {
        eprintln!(
            "safety envelope applied: {} gait parameters clamped into it",
            applied.parameters_clamped
        );
    }
    for joint in table.joints.iter().filter(|j| j.clamped_ticks > 0) {
        let [lower, upper] = joint.limits.unwrap_or_default();
        eprintln!(
            "clamped: {} at {} of {} ticks, to its limits [{lower:.4}, {upper:.4}] rad",
            joint.name,
            joint.clamped_ticks,
            table.angles.len()
        );
    }
    match &args.out {
        Some(path) => std::fs::write(path, text)
            .map_err(|e| anyhow::anyhow!("writing {}: {e}", path.display())),
        None => super::print(&text),
    }
}

/// Which part of the table a tick is in: played once, then looped.
fn section(table: &Playback, tick: usize) -> &'static str {
    if tick < table.ramp_ticks {
        "ramp"
    } else {
        "loop"
    }
}

/// One row per tick: `tick,time_s,section`, each joint's degrees, then its radians.
fn csv(table: &Playback) -> Result<String, std::fmt::Error> {
    let mut out = String::from("tick,time_s,section");
    for unit in ["deg", "rad"] {
        for joint in &table.joints {
            write!(out, ",{}_{unit}", joint.name)?;
        }
    }
    out.push('\n');
    for (tick, row) in table.angles.iter().enumerate() {
        write!(
            out,
            "{tick},{},{}",
            tick as f64 / table.hz,
            section(table, tick)
        )?;
        for angle in row {
            write!(out, ",{}", angle.to_degrees())?;
        }
        for angle in row {
            write!(out, ",{angle}")?;
        }
        out.push('\n');
    }
    Ok(out)
}

/// The table with its robot, rate, sections, joints (limits, rest, clamping) and the safety
/// envelope applied (null without one).
fn json(robot: &str, table: &Playback) -> serde_json::Result<String> {
    let degrees: Vec<Vec<f64>> = table
        .angles
        .iter()
        .map(|row| row.iter().map(|a| a.to_degrees()).collect())
        .collect();
    let value = serde_json::json!({
        "robot": robot,
        "hz": table.hz,
        "ramp_ticks": table.ramp_ticks,
        "loop_ticks": table.loop_ticks,
        "period_s": table.period_s,
        "joints": table.joints,
        "envelope": table.envelope,
        "angles_rad": table.angles,
        "angles_deg": degrees,
    });
    Ok(serde_json::to_string_pretty(&value)? + "\n")
}

/// A C header: the sizes as macros, the joint names, and the angles in degrees and radians,
/// the ramp's rows first.
fn c_array(robot: &str, table: &Playback) -> Result<String, std::fmt::Error> {
    let mut out = String::new();
    writeln!(
        out,
        "// trot export: robot {robot}, {} ticks per second: TROT_RAMP_TICKS rows of ramp-in \
         (play once), then TROT_LOOP_TICKS rows of one period (repeat). Angles clamped to the \
         joint limits.",
        table.hz
    )?;
    if let Some(applied) = &table.envelope {
        writeln!(
            out,
            "// The robot's safety envelope applied: {} gait parameters clamped into it.",
            applied.parameters_clamped
        )?;
    }
    writeln!(out, "#define TROT_JOINTS {}", table.joints.len())?;
    writeln!(out, "#define TROT_HZ {}", table.hz)?;
    writeln!(out, "#define TROT_RAMP_TICKS {}", table.ramp_ticks)?;
    writeln!(out, "#define TROT_LOOP_TICKS {}", table.loop_ticks)?;
    let names: Vec<String> = table
        .joints
        .iter()
        .map(|j| format!("{:?}", j.name))
        .collect();
    writeln!(
        out,
        "static const char *const trot_joint_names[TROT_JOINTS] = {{{}}};",
        names.join(", ")
    )?;
    for (unit, convert) in [("deg", f64::to_degrees as fn(f64) -> f64), ("rad", |a| a)] {
        writeln!(
            out,
            "static const float trot_angles_{unit}[TROT_RAMP_TICKS + TROT_LOOP_TICKS][TROT_JOINTS] = {{"
        )?;
        for row in &table.angles {
            let cells: Vec<String> = row.iter().map(|a| format!("{:.6}f", convert(*a))).collect();
            writeln!(out, "  {{{}}},", cells.join(", "))?;
        }
        writeln!(out, "}};")?;
    }
    Ok(out)
}
