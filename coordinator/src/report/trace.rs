//! Stand-in for `trot_worker::trace` (being written on its own branch): its types exactly as
//! announced, so that the drawings compile and are tested before it lands. Replaced by a
//! re-export of the real module at the merge.

/// One episode recorded for drawing.
#[derive(Debug, Clone)]
pub struct Trace {
    pub robot: String,
    pub joints: Vec<String>,
    pub times: Vec<f64>,
    /// [joint][sample]
    pub target_deg: Vec<Vec<f64>>,
    pub actual_deg: Vec<Vec<f64>>,
    pub frames: Vec<Frame>,
    pub fitness: f64,
}

/// The robot seen from the side at one moment.
#[derive(Debug, Clone)]
pub struct Frame {
    pub time: f64,
    /// Closed polygons, (forward m, up m).
    pub outlines: Vec<Vec<[f64; 2]>>,
    pub base: [f64; 2],
}
