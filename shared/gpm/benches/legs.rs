//! The 8 aircraft legs of the article's mission (Table 4 assignment) from the straight-line
//! guess SI: per-leg t_f, status, QPs, time, ms per QP, verification end error and the
//! flight's character. `cargo bench -p uavmp-gpm --bench legs -- [--legs 0,3] [--verbose]
//! [...]` (`-- --help` lists the knobs).

use clap::Parser;
use std::time::Instant;
use uavmp_gpm::{LegOptions, article_legs, solve_leg_si};

/// Knobs of the solver for experiments; the defaults are `LegOptions::default()`.
#[derive(Parser)]
struct Args {
    /// Legs to solve, by index (0-7); default all.
    #[arg(long, value_delimiter = ',')]
    legs: Option<Vec<usize>>,
    /// SQP trace per iteration.
    #[arg(long)]
    verbose: bool,
    /// Clarabel's tolerances.
    #[arg(long)]
    qp_tol: Option<f64>,
    /// Control penalty ε on α̇ and μ̇.
    #[arg(long)]
    penalty: Option<f64>,
    /// Longest interval (s) of the coarse start mesh; 0 = no coarse start.
    #[arg(long)]
    coarse: Option<f64>,
    /// First multipliers from a least-squares KKT solve.
    #[arg(long)]
    ls_multipliers: bool,
    /// Every QP by Clarabel (no dual active-set warm starts).
    #[arg(long)]
    no_active_set: bool,
    /// LG points per interval (intervals then at most 1.25 s per point unless --max-interval).
    #[arg(long)]
    n: Option<usize>,
    /// Longest interval (s) of the mesh.
    #[arg(long)]
    max_interval: Option<f64>,
    /// The mesh's duration as a multiple of the guess's.
    #[arg(long)]
    margin: Option<f64>,
    /// Each mesh by the SQP alone, with its coarse start (the method before the interior
    /// point).
    #[arg(long)]
    sqp: bool,
    /// The interior point's monotone barrier rule alone (no Mehrotra predictor–corrector).
    #[arg(long)]
    monotone_mu: bool,
    /// Passed by `cargo bench`; ignored.
    #[arg(long, hide = true)]
    bench: bool,
}

fn main() {
    // The solver's trace is `tracing` events: RUST_LOG=uavmp_gpm=trace shows the active-set
    // QPs and KKT sizes as well.
    let _ = tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn,uavmp_gpm=debug")),
        )
        .with_writer(std::io::stderr)
        .try_init();
    let a = Args::parse();
    let mut opts = LegOptions::default();
    opts.sqp.verbose = a.verbose;
    if a.sqp {
        opts.interior_point = None;
    }
    if let (true, Some(o)) = (a.monotone_mu, opts.interior_point.as_mut()) {
        o.adaptive_mu = false;
    }
    if let Some(t) = a.qp_tol {
        opts.sqp.qp_tol = t;
    }
    if let Some(e) = a.penalty {
        opts.sqp.control_penalty = vec![e, e, 0.0];
    }
    if let Some(h) = a.coarse {
        opts.coarse_start_interval_s = (h > 0.0).then_some(h);
    }
    opts.sqp.least_squares_multiplier_start |= a.ls_multipliers;
    if a.no_active_set {
        opts.sqp.active_set_qps = false;
    }
    if let Some(n) = a.n {
        opts = opts.with_points(n);
    }
    if let Some(h) = a.max_interval {
        opts.max_interval_s = h;
    }
    if let Some(m) = a.margin {
        opts.duration_margin = m;
    }
    println!(
        "settings: {} LG points per interval, intervals ≤ {} s at {}× the guessed duration, QP tol {:e}, control penalty {:?}, active-set QPs {}",
        opts.points_per_interval,
        opts.max_interval_s,
        opts.duration_margin,
        opts.sqp.qp_tol,
        opts.sqp.control_penalty,
        opts.sqp.active_set_qps
    );
    let pick = a.legs;
    println!(
        "{:<22} {:>5} {:>9} {:<11} {:>4} {:>4} {:>6} {:>5} {:>8} {:>7} {:>9} {:>8} {:>9} {:>8} {:>6} {:>6} {:>6}",
        "leg",
        "mesh",
        "t_f s",
        "status",
        "QPs",
        "AS",
        "el/reg",
        "IPM",
        "time ms",
        "ms/QP",
        "end err m",
        "dV m/s",
        "clear m",
        "dive m",
        "Vmax",
        "δ≥.99",
        "V_end"
    );
    let mut times = Vec::new();
    for (i, leg) in article_legs().iter().enumerate() {
        if pick.as_ref().is_some_and(|p| !p.contains(&i)) {
            continue;
        }
        let t0 = Instant::now();
        let s = solve_leg_si(&leg.aircraft, &leg.start, &leg.end, &leg.obstacles, &opts);
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        times.push(ms);
        let st = &s.gpm.stats;
        let v = &s.verification;
        let (status, reason) = s.status();
        println!(
            "{:<22} {:>2}x{:<2} {:>9.3} {:<11} {:>4} {:>4} {:>6} {:>5} {:>8.0} {:>7.1} {:>9.2} {:>8.3} {:>9.1} {:>8.0} {:>6.1} {:>6.2} {:>6.1}",
            leg.name,
            s.gpm.intervals.len(),
            s.gpm.intervals[0].u.len(),
            s.gpm.t_f,
            status,
            st.qps,
            st.active_set_qps,
            format!("{}/{}", st.elastic_qps, st.regularised_retries),
            st.ipm_iterations,
            ms,
            st.qp_time_s * 1e3 / st.qps.max(1) as f64,
            v.end_position_error_m,
            v.end_speed_error_mps,
            v.min_obstacle_clearance_m,
            s.summary.min_altitude_below_start_m,
            s.summary.max_speed_mps,
            s.summary.full_throttle_share,
            s.summary.end_speed_mps,
        );
        if let Some(reason) = reason {
            println!("    reason: {reason}");
        }
        if v.worst_bound.share > 0.0 {
            println!(
                "    worst bound excess on the 0.1-s grid: {} {:.3e} ({:.3} % of its range)",
                v.worst_bound.name,
                v.worst_bound.amount,
                100.0 * v.worst_bound.share
            );
        }
    }
    times.sort_by(|a, b| a.partial_cmp(b).unwrap());
    if !times.is_empty() {
        println!(
            "median solve time per leg: {:.0} ms (wall clock of solve_leg_si; a leg turning more than 135° is solved both ways round on the coarse mesh)",
            times[times.len() / 2]
        );
    }
}
