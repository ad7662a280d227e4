//! The `planar` command-line tool. Without a subcommand it runs the paper's section 5
//! experiment (the built-in default scenario) and writes its results.

use clap::{Parser, Subcommand};
use planar::cli;
use std::process::ExitCode;

/// Planar multibody dynamics and Featherstone's balance controller.
#[derive(Parser, Debug)]
#[command(name = "planar", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a balance experiment (default: the paper's section 5) and write its results.
    Simulate(cli::simulate::Args),
    /// Print the planar model reduced from a URDF file.
    Inspect(cli::inspect::Args),
    /// Dynamics quantities of a URDF robot at one state.
    Dynamics(cli::dynamics::Args),
    /// Balance plant gains, controller gains and torques at one state.
    Balance(Box<cli::balance::Args>),
    /// Balance-ability atlas: plant gains over poses and designs (or merge its shards).
    Atlas(cli::atlas::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        None => cli::simulate::run(cli::simulate::Args::default()),
        Some(Command::Simulate(a)) => cli::simulate::run(a),
        Some(Command::Inspect(a)) => cli::inspect::run(a).map_err(cli::Failure::from),
        Some(Command::Dynamics(a)) => cli::dynamics::run(a).map_err(cli::Failure::from),
        Some(Command::Balance(a)) => cli::balance::run(*a).map_err(cli::Failure::from),
        Some(Command::Atlas(a)) => cli::atlas::run(a).map_err(cli::Failure::from),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            cli::err(&format!("planar: {}", f.message));
            ExitCode::from(f.code)
        }
    }
}
