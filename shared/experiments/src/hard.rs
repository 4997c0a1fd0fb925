//! The hard-leg study (`uavmp experiment hard`, docs/results.md "Hard legs"): seeded legs of
//! the kinds of `uavmp_paths::hard` — short chords, large climbs, helices, ends next to a
//! dome, loops — each optimised by GPM from each guess, in the random study's sample format
//! (resumable, one row per leg and guess), with its tables and one more: how many samples of
//! each kind and guess ended in each status, so a leg that does not converge says why.

use crate::ExperimentError;
use crate::random::{numbered, read_samples, run_study, write_tables};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use uavmp_model::Aircraft;
use uavmp_paths::guess::GuessKind;
use uavmp_paths::hard::{HardKind, hard_legs};

#[derive(Debug, Clone)]
pub struct HardOptions {
    pub legs_per_kind: usize,
    pub seed: u64,
    pub guesses: Vec<GuessKind>,
}

impl Default for HardOptions {
    fn default() -> Self {
        HardOptions {
            legs_per_kind: 40,
            seed: 1,
            guesses: vec![GuessKind::Si, GuessKind::Ci],
        }
    }
}

/// What the hard-leg study wrote.
#[derive(Debug, Clone)]
pub struct HardReport {
    pub files: Vec<PathBuf>,
    pub samples: usize,
    pub resumed: usize,
    /// Per kind: (legs with a CBC path, of them converged and flyable from CI).
    pub ci_converged: Vec<(HardKind, usize, usize)>,
}

/// Runs (or resumes) the hard-leg study into `out`; `progress(done, total)` per sample.
pub fn run_hard(
    out: &Path,
    opts: &HardOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<HardReport, ExperimentError> {
    let config = serde_json::json!({
        "study": "hard",
        "samples_format": 2,
        "legs_per_kind": opts.legs_per_kind,
        "seed": opts.seed,
        "guesses": opts.guesses.iter().map(|g| g.name()).collect::<Vec<_>>(),
    });
    let ac = Aircraft::default();
    let n = opts.legs_per_kind;
    let legs = numbered(HardKind::ALL.map(|k| hard_legs(k, n, opts.seed, &ac)), n);
    let (config_file, samples_file, total, resumed) =
        run_study(out, &config, &legs, &opts.guesses, &ac, progress)?;
    let samples = read_samples(&samples_file)?;
    let mut files = vec![config_file, samples_file];
    files.extend(write_tables(
        out,
        &samples,
        &HardKind::ALL.map(HardKind::name),
    )?);

    // Status counts per kind and guess.
    let mut counts: BTreeMap<(usize, String, String), usize> = BTreeMap::new();
    for s in &samples {
        let Some(ki) = HardKind::ALL.iter().position(|k| k.name() == s.class) else {
            continue;
        };
        *counts
            .entry((ki, s.guess.to_uppercase(), s.status.clone()))
            .or_default() += 1;
    }
    let mut t = String::from("class,method,status,samples\n");
    for ((ki, g, status), n) in &counts {
        writeln!(t, "{},{g},{status},{n}", HardKind::ALL[*ki].name()).unwrap();
    }
    let f = out.join("statuses.csv");
    crate::write_text(&f, &t)?;
    files.push(f);

    let ci_converged = HardKind::ALL
        .iter()
        .map(|k| {
            let ci: Vec<_> = samples
                .iter()
                .filter(|s| s.class == k.name() && s.guess == "ci" && s.status != "no_guess")
                .collect();
            (*k, ci.len(), ci.iter().filter(|s| s.converged()).count())
        })
        .collect();
    Ok(HardReport {
        files,
        samples: total,
        resumed,
        ci_converged,
    })
}
