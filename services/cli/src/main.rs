//! `uavmp`: the command-line front of the planner. Parses arguments and calls the stage
//! libraries; input problems exit with code 2 and a message naming the field.

mod commands;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "uavmp",
    version,
    about = "Mission planning for teams of fixed-wing UAVs"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Plan a whole mission (the article's scenario when no file is given).
    Plan {
        /// Mission file (JSON); the embedded article mission when absent.
        mission: Option<PathBuf>,
        /// Folder for the result JSON.
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
    /// Stage 1: the CBC edge-cost graph of a mission.
    Edges {
        mission: PathBuf,
        /// Print the stage-2 PROBLEM (input of `uavmp assign`) instead of the edges.
        #[arg(long)]
        problem: bool,
        /// Omit the path samples from the output.
        #[arg(long)]
        no_samples: bool,
    },
    /// Stage 1 for one edge: `{"from", "to", "obstacles", "aircraft"}`.
    Path { request: PathBuf },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Plan { mission, out } => commands::plan(mission.as_deref(), &out),
        Command::Edges {
            mission,
            problem,
            no_samples,
        } => commands::edges(&mission, problem, no_samples),
        Command::Path { request } => commands::path(&request),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            if e.downcast_ref::<uavmp_model::InputError>().is_some() {
                ExitCode::from(2)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}
