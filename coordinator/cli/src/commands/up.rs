//! `trot up`: the embedded default. The paper's split study (one budget as 1, 2, 4 and 8
//! candidates per round) on a local cluster, at a budget that takes a few minutes on a
//! laptop (`--full`: the paper's 1000 evaluations, with 5 seeds), ending with the report's
//! headline table and path. The workers are stopped on the way out, also on Ctrl-C.

use super::study::{DEFAULT_SEEDS, conduct, split_configs};
use crate::cli::UpArgs;
use trot_proto::StudyKind;

/// The quick study's budget and seeds, and the full one's budget.
const QUICK_EVALUATIONS: u64 = 400;
const QUICK_SEEDS: u32 = 3;
const FULL_EVALUATIONS: u64 = 1000;
const CANDIDATES: [u32; 4] = [1, 2, 4, 8];

pub async fn run(args: &UpArgs) -> anyhow::Result<()> {
    let (evaluations, seeds) = if args.full {
        (FULL_EVALUATIONS, DEFAULT_SEEDS)
    } else {
        (QUICK_EVALUATIONS, QUICK_SEEDS)
    };
    let configs = split_configs(evaluations, &CANDIDATES);
    conduct(
        StudyKind::Split,
        configs,
        None,
        &args.study,
        &args.study.strategy,
        seeds,
    )
    .await
}
