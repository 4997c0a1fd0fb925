//! `uavmp experiment paper|random|hard|fidelity`: the article's experiments, the hard-leg
//! study and the fidelity of the assignment under flown times,
//! with a progress line on stderr and a summary of what was written.

use anyhow::{Result, bail};
use clap::Subcommand;
use std::path::PathBuf;
use uavmp_experiments::{
    FidelityOptions, HardOptions, RandomOptions, run_fidelity, run_hard, run_paper, run_random,
};
use uavmp_model::InputError;
use uavmp_paths::guess::GuessKind;

#[derive(Subcommand)]
pub enum ExperimentCmd {
    /// The article's section 6.2: its scenario, Table 4, Figures 8–10.
    Paper {
        #[arg(long, default_value = "out/experiment-paper")]
        out: PathBuf,
    },
    /// The article's section 6.3: random legs of the six classes, Table 5, Figures 11–12.
    /// Interrupt at any time; the same command resumes.
    Random {
        /// Random legs per scenario class.
        #[arg(long, default_value_t = 200)]
        samples: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, default_value = "out/experiment-random")]
        out: PathBuf,
        /// Initial guesses to compare, comma-separated.
        #[arg(long, default_value = "si,bi,vi,ci,cr")]
        guesses: String,
        /// Random missions (3–7 UAVs, 10–34 targets) timed through stages 1 and 2.
        #[arg(long, default_value_t = 5)]
        missions: usize,
    },
    /// Hard legs the article does not draw: short chords (0.3–10 km), large climbs, helices,
    /// ends next to a dome, loops to the same point. Interrupt at any time; the same command
    /// resumes.
    Hard {
        /// Seeded legs per kind.
        #[arg(long, default_value_t = 40)]
        legs: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, default_value = "out/experiment-hard")]
        out: PathBuf,
        /// Initial guesses to compare, comma-separated.
        #[arg(long, default_value = "si,ci")]
        guesses: String,
    },
    /// Seeded small missions (3 UAVs × 6 targets, 4 × 8, with domes) where GPM flies every
    /// edge: F under flown times of the article's hierarchy, the flight-time cost, the closed
    /// loop from each, and the optimum on all-edges-flown costs. Resumes by mission.
    Fidelity {
        #[arg(long, default_value_t = 6)]
        missions: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, default_value = "out/experiment-fidelity")]
        out: PathBuf,
    },
}

/// `--guesses`: a comma-separated list of guess names.
fn parse_guesses(list: &str) -> Result<Vec<GuessKind>> {
    let mut kinds = Vec::new();
    for g in list.split(',').map(str::trim).filter(|g| !g.is_empty()) {
        match GuessKind::parse(g) {
            Some(k) => kinds.push(k),
            None => bail!(InputError::single(
                "--guesses",
                "",
                format!("\"{g}\" is not one of si, bi, vi, ci, cr")
            )),
        }
    }
    if kinds.is_empty() {
        bail!(InputError::single("--guesses", "", "names no guess"));
    }
    Ok(kinds)
}

/// A progress bar on stderr (crate::progress) for `what`.
fn progress_bar(what: &'static str) -> impl Fn(usize, usize) + Sync {
    let bar = crate::progress::Progress::new();
    move |done: usize, total: usize| bar.show(what, done, total)
}

pub fn run(cmd: ExperimentCmd) -> Result<()> {
    match cmd {
        ExperimentCmd::Paper { out } => {
            let r = run_paper(&out, &progress_bar("GPM legs"))?;
            println!(
                "our assignment: F = {:.1} s; the article's Table 4 under our costs: F = {}",
                r.our_objective,
                r.article_objective
                    .map_or("infeasible".into(), |f| format!("{f:.1} s"))
            );
            println!("all legs converged: {}", r.all_legs_converged);
            for f in &r.files {
                println!("wrote {}", f.display());
            }
        }
        ExperimentCmd::Random {
            samples,
            seed,
            out,
            guesses,
            missions,
        } => {
            let kinds = parse_guesses(&guesses)?;
            if samples == 0 {
                bail!(InputError::single("--samples", "", "must be at least 1"));
            }
            let opts = RandomOptions {
                samples_per_class: samples,
                seed,
                guesses: kinds,
                missions,
            };
            let r = run_random(&out, &opts, &progress_bar("samples"))?;
            println!(
                "{} samples ({} from an earlier run, resumed)",
                r.samples, r.resumed
            );
            for f in &r.files {
                println!("wrote {}", f.display());
            }
        }
        ExperimentCmd::Hard {
            legs,
            seed,
            out,
            guesses,
        } => {
            let guesses = parse_guesses(&guesses)?;
            if legs == 0 {
                bail!(InputError::single("--legs", "", "must be at least 1"));
            }
            let opts = HardOptions {
                legs_per_kind: legs,
                seed,
                guesses,
            };
            let r = run_hard(&out, &opts, &progress_bar("samples"))?;
            println!(
                "{} samples ({} from an earlier run, resumed)",
                r.samples, r.resumed
            );
            for (kind, with_path, converged) in &r.ci_converged {
                println!(
                    "{}: GPM from CI converged and flyable on {converged} of {with_path} legs with a CBC path",
                    kind.name()
                );
            }
            for f in &r.files {
                println!("wrote {}", f.display());
            }
        }
        ExperimentCmd::Fidelity {
            missions,
            seed,
            out,
        } => {
            if missions == 0 {
                bail!(InputError::single("--missions", "", "must be at least 1"));
            }
            let r = run_fidelity(
                &out,
                &FidelityOptions { missions, seed },
                &progress_bar("GPM legs"),
            )?;
            let head: String = uavmp_experiments::fidelity::METHODS
                .iter()
                .map(|m| format!(" {m:>16}"))
                .collect();
            println!("{:<28} {:>6}{head}", "mission", "failed");
            for row in &r.rows {
                let f: String = row
                    .f
                    .iter()
                    .map(|x| {
                        format!(
                            " {:>16}",
                            x.map_or("not flown".into(), |v| format!("{v:.1}"))
                        )
                    })
                    .collect();
                println!("{:<28} {:>6}{f}", row.mission, row.legs_failed);
            }
            for f in &r.files {
                println!("wrote {}", f.display());
            }
        }
    }
    Ok(())
}
