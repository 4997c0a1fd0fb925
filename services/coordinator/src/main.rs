//! `coordinator`: parses arguments and runs the coordinator library (docs/deploy.md).

use clap::Parser;
use std::path::PathBuf;
use std::time::Duration;
use uavmp_bus::ZenohArgs;
use uavmp_bus::process::ZenohFlags;
use uavmp_paths::guess::GuessKind;
use uavmp_pipeline::PlanOptions;

#[derive(Parser)]
#[command(
    name = "coordinator",
    version,
    about = "uavmp coordinator: front door and leg dispatch"
)]
struct Args {
    /// Folder of the crash-safe mission store.
    #[arg(long, default_value = "uavmp-state")]
    state_dir: PathBuf,
    /// Zenoh options; without a config file the coordinator is a peer listening on
    /// tcp/127.0.0.1:7447 unless `-l` names other endpoints.
    #[command(flatten)]
    zenoh: ZenohFlags,
    /// A leg unanswered for this long is dispatched again.
    #[arg(long, default_value = "900", value_parser = uavmp_bus::process::seconds)]
    leg_timeout_s: Duration,
    /// Attempts of one leg before its mission fails.
    #[arg(long, default_value_t = 5)]
    max_attempts: u32,
    /// Seed of the assignment heuristic (as `uavmp plan --seed`).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// This host's id (default: /etc/machine-id); workers with the same id send their
    /// trajectories through iceoryx2 shared memory.
    #[arg(long)]
    host_id: Option<String>,
    /// Allow plain-TCP listen endpoints beyond loopback (unauthenticated, unencrypted: only
    /// on a network you trust; docs/deploy.md).
    #[arg(long)]
    insecure: bool,
    /// The most workers served at once; further worker tokens are ignored (and counted).
    #[arg(long, default_value_t = 64)]
    max_workers: usize,
    /// The most missions planning or running at once; further submissions get a "busy" answer.
    #[arg(long, default_value_t = 64)]
    max_missions: usize,
    /// The most bytes of mission files planning or running at once (each is kept in memory
    /// and sent with every one of its jobs); default 64 MiB.
    #[arg(long, default_value_t = 64 << 20)]
    max_inflight_bytes: usize,
    /// The most missions of one client planning or running at once; its further submissions
    /// get a "busy" answer while other clients' are accepted.
    #[arg(long, default_value_t = 16)]
    max_missions_per_client: usize,
    /// Initial guess of every leg: si, bi, vi, ci or cr (as `uavmp plan --guess`).
    #[arg(long, default_value = "ci")]
    guess: String,
}

fn main() -> anyhow::Result<()> {
    let a = Args::parse();
    uavmp_bus::process::init_logging(uavmp_bus::process::PROCESS_LOG_FILTER);
    let Some(guess) = GuessKind::parse(&a.guess) else {
        anyhow::bail!("--guess: \"{}\" is not one of si, bi, vi, ci, cr", a.guess);
    };
    if let Some(ep) = a
        .zenoh
        .listen
        .iter()
        .find(|e| e.starts_with("tcp/") && !uavmp_bus::net::is_loopback_endpoint(e))
        && !a.insecure
    {
        anyhow::bail!(
            "-l {ep}: plain TCP beyond loopback lets anyone who reaches the port submit and read missions; listen with TLS (uavmp certs, docs/deploy.md) or pass --insecure"
        );
    }
    let opts = uavmp_coordinator::Options {
        state_dir: a.state_dir,
        zenoh: ZenohArgs {
            // Nothing the coordinator receives may be larger than the codec's limit (a
            // mission is at most 4 MiB, a leg reply at most the codec's 32 MiB): zenoh drops
            // larger messages before it buffers them whole.
            max_message_bytes: Some(uavmp_bus::MAX_MESSAGE_BYTES + (1 << 20)),
            ..a.zenoh.args("peer", true)
        },
        leg_timeout: a.leg_timeout_s,
        max_attempts: a.max_attempts,
        plan: PlanOptions {
            seed: a.seed,
            guess,
            ..PlanOptions::default()
        },
        guess_name: a.guess,
        host_id: a.host_id.unwrap_or_else(uavmp_bus::local::host_id),
        max_workers: a.max_workers.max(1),
        max_missions: a.max_missions.max(1),
        max_inflight_bytes: a.max_inflight_bytes,
        max_missions_per_client: a.max_missions_per_client.max(1),
    };
    uavmp_coordinator::run(opts)?;
    Ok(())
}
