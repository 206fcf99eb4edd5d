//! `trot cli-reference` (hidden): the command reference in Markdown, generated from the clap
//! definitions by clap-markdown, so that docs/cli.md cannot drift from `--help`. It prints the
//! part of docs/cli.md below the file's hand-written head; tests/cli.rs compares the two, and
//! rewrites that part with TROT_BLESS=1.

use crate::cli::Cli;
use clap_markdown::MarkdownOptions;

/// Every command's help (its long help, usage, arguments, options and defaults) as Markdown,
/// with a table of contents.
pub fn markdown() -> String {
    let options = MarkdownOptions::new()
        .title("Reference".into())
        .show_footer(false);
    clap_markdown::help_markdown_custom::<Cli>(&options)
}
