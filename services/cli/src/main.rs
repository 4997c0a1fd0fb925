//! `uavmp`: the command-line front of the planner. Parses arguments and calls the stage
//! libraries; input problems exit with code 2 and a message naming the field, a result with
//! a leg that is not converged with code 3 (unless --allow-partial).

mod certs;
mod commands;
mod experiment;
mod output;
mod progress;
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
        /// Closed loop: re-assign on the flown t_f of the optimised legs until an assignment
        /// repeats (docs/method.md "Closed-loop assignment").
        #[arg(long)]
        refine: bool,
        /// Round budget of --refine.
        #[arg(long, default_value_t = uavmp_pipeline::refine::DEFAULT_ROUNDS, requires = "refine")]
        refine_rounds: usize,
        #[command(flatten)]
        exports: output::ExportOpts,
    },
    /// Write a result in an operator's formats: QGroundControl plans, GeoJSON, KML, CSV.
    Export {
        /// A result.json of `uavmp plan`, `uavmp result --out` or `uavmp submit --wait`.
        result: PathBuf,
        /// Formats: qgc, geojson, kml, csv (comma-separated or repeated).
        #[arg(long, short = 'f', value_delimiter = ',', required = true)]
        format: Vec<uavmp_export::Format>,
        /// Folder for the files.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Sampling rate of the trajectories in Hz [default: 10 for csv, 1 for the others].
        #[arg(long)]
        rate: Option<f64>,
        /// Where the plane of a mission without an `origin` lies: LAT,LON[,ALT_AMSL].
        #[arg(long, value_parser = output::parse_origin)]
        origin: Option<uavmp_model::Origin>,
    },
    /// A development CA, certificates and zenoh configurations for a stack secured by
    /// mutual TLS and access control by role (docs/deploy.md); the CA is kept and reused when
    /// the folder has one. Roles by name: worker…, edge-cost…, assigner…, operator…, else client.
    Certs {
        /// Folder of the CA, the certificates and the zenoh configurations.
        #[arg(long, default_value = "certs")]
        dir: PathBuf,
        /// Names the certificates are valid for (DNS names or IP addresses; repeatable).
        #[arg(long = "host", default_values_t = ["localhost".to_string(), "127.0.0.1".to_string()])]
        hosts: Vec<String>,
        /// The coordinator's TLS endpoint, written into the zenoh configurations.
        #[arg(long, default_value = "tls/127.0.0.1:7447")]
        endpoint: String,
        /// Identities to make [default: coordinator edge-cost assigner worker client].
        names: Vec<String>,
    },
    /// Mission files.
    Mission {
        #[command(subcommand)]
        which: MissionCmd,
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
        /// A key of your choosing: the same mission submitted again under the same key gets
        /// the same mission id (safe to retry after a lost answer).
        #[arg(long)]
        idempotency_key: Option<String>,
        /// Closed loop in the stack, as `uavmp plan --refine` (sets the mission's
        /// `refine_rounds`).
        #[arg(long)]
        refine: bool,
        /// Round budget of --refine (1–20).
        #[arg(long, default_value_t = uavmp_pipeline::refine::DEFAULT_ROUNDS, requires = "refine")]
        refine_rounds: usize,
        #[command(flatten)]
        exports: output::ExportOpts,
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
        exports: output::ExportOpts,
        #[command(flatten)]
        zenoh: remote::ZenohOpts,
    },
}

#[derive(Subcommand)]
enum MissionCmd {
    /// A seeded random mission shaped like the article's random study (the generator the
    /// tests and benchmarks use); valid by construction, written as JSON.
    Random {
        #[arg(long, default_value_t = 3)]
        uavs: usize,
        #[arg(long, default_value_t = 8)]
        targets: usize,
        /// Hemispherical no-fly domes (placed between targets; fewer when they do not fit).
        #[arg(long, default_value_t = 2)]
        domes: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Place it on WGS-84 with this origin: LAT,LON[,ALT_AMSL].
        #[arg(long, value_parser = output::parse_origin)]
        origin: Option<uavmp_model::Origin>,
        /// File to write [default: standard output].
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Check a mission file and print it as the planner reads it (plane coordinates).
    Check { mission: PathBuf },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // The CLI's output is its own; logs go to stderr. zenoh's connection warnings repeat
    // what the CLI's own error says, so they show only with RUST_LOG (e.g. zenoh=warn).
    uavmp_bus::process::init_logging("warn,zenoh=error");
    let result = match cli.command {
        Command::Plan {
            mission,
            out,
            seed,
            guess,
            allow_partial,
            refine,
            refine_rounds,
            exports,
        } => commands::plan(
            mission.as_deref(),
            &out,
            seed,
            &guess,
            refine.then_some(refine_rounds),
            &exports,
        )
        .and_then(|all| commands::partial(all, allow_partial)),
        Command::Export {
            result,
            format,
            out,
            rate,
            origin,
        } => output::export(
            &result,
            &format,
            &out,
            &output::ExportOpts {
                export: Vec::new(),
                rate,
                origin,
            },
        ),
        Command::Certs {
            dir,
            hosts,
            endpoint,
            names,
        } => certs::certs(&dir, &hosts, &names, &endpoint).map(|files| {
            for f in files {
                println!("{}", f.display());
            }
        }),
        Command::Mission { which } => match which {
            MissionCmd::Random {
                uavs,
                targets,
                domes,
                seed,
                origin,
                out,
            } => commands::random_mission(uavs, targets, domes, seed, origin, out.as_deref()),
            MissionCmd::Check { mission } => commands::check_mission(&mission),
        },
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
            idempotency_key,
            refine,
            refine_rounds,
            exports,
            zenoh,
        } => remote::submit(
            &mission,
            wait,
            out.as_deref(),
            idempotency_key.as_deref(),
            refine.then_some(refine_rounds),
            &exports,
            &zenoh,
        )
        .and_then(|all| commands::partial(all, allow_partial)),
        Command::Status { id, zenoh } => remote::status(&id, &zenoh),
        Command::Result {
            id,
            out,
            exports,
            zenoh,
        } => remote::result(&id, out.as_deref(), &exports, &zenoh),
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
