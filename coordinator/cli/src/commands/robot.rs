//! `trot robot show`: what was loaded from a robot bundle.

use crate::views::robot::RobotView;
use crate::views::{KeyOrder, to_json};
use std::path::Path;

pub fn show(path: &Path, as_json: bool) -> anyhow::Result<()> {
    let (bundle, model) = super::load_model(path)?;
    let view = RobotView::new(&bundle, &model);
    if as_json {
        super::print(&to_json(&view, KeyOrder::Sorted)?)
    } else {
        super::print(&view.text()?)
    }
}
