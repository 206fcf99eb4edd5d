//! `trot`: one binary for every role of the trot cluster (coordinator, worker, local cluster,
//! client, simulator). The cluster itself is the `trot_coordinator` library; this binary is
//! its command line.
//!
//! Layout:
//! - [`cli`]: the command line (clap), every command and flag with its help text, a module per
//!   command group;
//! - [`commands`]: one module per command, each taking its parsed arguments;
//! - [`views`]: what the commands print, as JSON (typed views) and as text;
//! - [`exit`]: what the process's exit code means;
//! - [`logs`]: where log lines go, as text or JSON;
//! - [`fd_limit`]: the open-file limit raised to its hard limit (the coordinator, the bench).

mod cli;
mod commands;
mod exit;
mod fd_limit;
mod logs;
mod views;

use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = cli::Cli::parse();
    logs::init(cli.log_format);
    match commands::run(cli.command) {
        Ok(()) => exit::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            exit::code_for(&error)
        }
    }
}
