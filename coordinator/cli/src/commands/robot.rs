//! `trot robot show`: what was loaded from a robot bundle.

use serde_json::json;
use std::fmt::Write;
use std::path::Path;
use trot_worker::bundle::ManifestSource;

pub fn show(path: &Path, as_json: bool) -> anyhow::Result<()> {
    let (bundle, model) = super::load_model(path)?;
    let manifest = &bundle.manifest;
    let source = match &bundle.manifest_source {
        ManifestSource::File(path) => path.display().to_string(),
        ManifestSource::Inferred => "inferred from the URDF (no robot.toml)".into(),
        ManifestSource::Builtin => "built into trot".into(),
    };
    let urdf = &bundle.urdf.robot;
    if as_json {
        let joints: Vec<_> = urdf
            .joints
            .iter()
            .map(|j| {
                json!({"name": j.name, "type": format!("{:?}", j.joint_type).to_lowercase(),
                            "parent": j.parent.link, "child": j.child.link})
            })
            .collect();
        let driven: Vec<_> = manifest
            .joints
            .iter()
            .enumerate()
            .map(|(i, j)| {
                json!({"name": j.name, "amplitude": j.amplitude, "phase": j.phase,
                                 "offset": j.offset, "motor": manifest.gains(i)})
            })
            .collect();
        let report = json!({
            "name": bundle.name,
            "manifest": source,
            "urdf": bundle.urdf_path,
            "mass_kg": model.mass(),
            "spawn": {"height": model.spawn_height, "rpy": manifest.spawn.rpy,
                      "forward": manifest.spawn.forward},
            "friction": manifest.contact.friction,
            "omega": manifest.omega,
            "links": model.links,
            "joints": joints,
            "driven_joints": driven,
            "meshes": bundle.meshes().iter().map(|m| &m.path).collect::<Vec<_>>(),
        });
        return super::print(&format!("{}\n", serde_json::to_string_pretty(&report)?));
    }
    let mut out = String::new();
    writeln!(out, "robot     {}", bundle.name)?;
    writeln!(out, "manifest  {source}")?;
    writeln!(out, "urdf      {}", bundle.urdf_path.display())?;
    writeln!(
        out,
        "mass      {:.3} kg in {} links, {} joints ({} driven)",
        model.mass(),
        model.links.len(),
        urdf.joints.len(),
        manifest.joints.len()
    )?;
    writeln!(
        out,
        "spawn     base at {:.3} m, rpy {:?} rad, forward {:?}",
        model.spawn_height, manifest.spawn.rpy, manifest.spawn.forward
    )?;
    writeln!(out, "friction  {}", manifest.contact.friction)?;
    writeln!(out, "\nlinks (mass kg, collision shapes)")?;
    for link in &model.links {
        writeln!(
            out,
            "  {:<28} {:>8.4} {:>3}",
            link.name, link.mass, link.colliders
        )?;
    }
    writeln!(out, "\njoints")?;
    for joint in &urdf.joints {
        writeln!(
            out,
            "  {:<28} {:<10} {} -> {}",
            joint.name,
            format!("{:?}", joint.joint_type).to_lowercase(),
            joint.parent.link,
            joint.child.link
        )?;
    }
    writeln!(
        out,
        "\ngait: omega in {:?} rad/s; per driven joint, in gait order (rad)",
        manifest.omega
    )?;
    writeln!(
        out,
        "  {:<3} {:<28} {:<14} {:<14} {:<16} motor (stiffness, damping, max force)",
        "#", "joint", "amplitude", "phase", "offset"
    )?;
    for (i, joint) in manifest.joints.iter().enumerate() {
        let gains = manifest.gains(i);
        let range = |[a, b]: [f64; 2]| format!("[{a:.3}, {b:.3}]");
        writeln!(
            out,
            "  {:<3} {:<28} {:<14} {:<14} {:<16} {}, {}, {}",
            i + 1,
            joint.name,
            range(joint.amplitude),
            range(joint.phase),
            range(joint.offset),
            gains.stiffness,
            gains.damping,
            gains.max_force
        )?;
    }
    if !bundle.meshes().is_empty() {
        writeln!(out, "\nmeshes (as convex hulls)")?;
        for mesh in bundle.meshes() {
            writeln!(out, "  {:<28} {}", mesh.link, mesh.path.display())?;
        }
    }
    super::print(&out)
}
