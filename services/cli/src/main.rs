//! `uavmp`: the command-line front of the planner. Parses arguments and calls the stage
//! libraries; input problems exit with code 2 and a message naming the field, a result with
//! a leg that is not converged with code 3 (unless --allow-partial).

mod commands;
mod experiment;
mod remote;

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
        /// Folder for the result JSON and the per-leg CSV files.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Seed of the assignment heuristic.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Initial guess of every leg: si, bi, vi, ci or cr.
        #[arg(long, default_value = "ci")]
        guess: String,
        /// Exit 0 even when a leg is not converged (the result says so either way).
        #[arg(long)]
        allow_partial: bool,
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
    /// Stage 2: solve a PROBLEM file (as `uavmp edges --problem` writes it).
    Assign { problem: PathBuf },
    /// Stage 3 for one leg: `{"from", "to", "obstacles", "aircraft", "initial_guess", "nodes"}`.
    Leg {
        request: PathBuf,
        /// Exit 0 even when the leg is not converged.
        #[arg(long)]
        allow_partial: bool,
    },
    /// The article's experiments with tables and figures.
    Experiment {
        #[command(subcommand)]
        which: experiment::ExperimentCmd,
    },
    /// Submit a mission to the planner stack over zenoh; prints its id.
    Submit {
        mission: PathBuf,
        /// Show progress until the mission is done, then write its result (result.json and a
        /// CSV per leg, as `uavmp plan`) into --out.
        #[arg(long)]
        wait: bool,
        /// Folder for the result with --wait [default: out].
        #[arg(long, requires = "wait")]
        out: Option<PathBuf>,
        /// With --wait: exit 0 even when a leg is not converged.
        #[arg(long, requires = "wait")]
        allow_partial: bool,
        #[command(flatten)]
        zenoh: remote::ZenohOpts,
    },
    /// State of a submitted mission: `{"state", "legs_done", "legs_total"}`.
    Status {
        id: String,
        #[command(flatten)]
        zenoh: remote::ZenohOpts,
    },
    /// Result of a finished mission (the JSON of `uavmp plan`); with --out, written as files.
    Result {
        id: String,
        #[arg(long)]
        out: Option<PathBuf>,
        #[command(flatten)]
        zenoh: remote::ZenohOpts,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Plan {
            mission,
            out,
            seed,
            guess,
            allow_partial,
        } => commands::plan(mission.as_deref(), &out, seed, &guess)
            .and_then(|all| commands::partial(all, allow_partial)),
        Command::Edges {
            mission,
            problem,
            no_samples,
        } => commands::edges(&mission, problem, no_samples),
        Command::Path { request } => commands::path(&request),
        Command::Assign { problem } => commands::assign(&problem),
        Command::Leg {
            request,
            allow_partial,
        } => commands::leg(&request).and_then(|ok| commands::partial(ok, allow_partial)),
        Command::Experiment { which } => experiment::run(which),
        Command::Submit {
            mission,
            wait,
            out,
            allow_partial,
            zenoh,
        } => remote::submit(&mission, wait, out.as_deref(), &zenoh)
            .and_then(|all| commands::partial(all, allow_partial)),
        Command::Status { id, zenoh } => remote::status(&id, &zenoh),
        Command::Result { id, out, zenoh } => remote::result(&id, out.as_deref(), &zenoh),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            if e.downcast_ref::<uavmp_model::InputError>().is_some() {
                ExitCode::from(2)
            } else if e.downcast_ref::<commands::NotConverged>().is_some() {
                ExitCode::from(3)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}
