//! The peer bench's records and summaries: medians, ranges, ratios, labels.

use super::*;

#[derive(Clone)]
pub(crate) struct Ours {
    /// Timed before, between and after CasADi's solves of the leg (`ms`).
    pub(crate) timings_ms: Vec<f64>,
    pub(crate) t_f: f64,
    /// Converged and flyable (`LegSolution::is_converged`).
    pub(crate) converged: bool,
    pub(crate) status: String,
    pub(crate) reason: Option<String>,
    pub(crate) qps: usize,
}

impl Ours {
    /// The median of the timings (with one CasADi solve per leg the mean of the two around
    /// it, so that a linear drift of the machine's speed cancels in the ratio).
    pub(crate) fn ms(&self) -> f64 {
        median(&mut self.timings_ms.clone()).unwrap_or(f64::NAN)
    }
}

pub(crate) struct Record {
    pub(crate) article: bool,
    pub(crate) ours: Ours,
    pub(crate) theirs: Vec<Theirs>,
    pub(crate) ratio: Option<f64>,
    pub(crate) diff: Option<f64>,
}

/// Medians and ranges of one group of legs: each solver's times over the legs it solved,
/// the ratio and the t_f difference over the legs both ours and FATROP-cg solved.
pub(crate) fn summarize(name: &str, rs: &[&Record]) {
    println!(
        "
{name} ({}):",
        rs.len()
    );
    let names = ["FATROP-cg", "IPOPT-cg", "IPOPT"];
    let line = |label: &str, mut v: Vec<f64>, solved: usize, extra: String| {
        let r = range(&v);
        println!(
            "  {label:<10} solved {solved:>2}/{}{extra}; median {} ms, range {}",
            rs.len(),
            opt(median(&mut v), 0),
            r.map_or("-".into(), |(a, b)| format!("{a:.0}–{b:.0} ms")),
        );
    };
    let conv: Vec<f64> = rs
        .iter()
        .filter(|r| r.ours.converged)
        .map(|r| r.ours.ms())
        .collect();
    let n = conv.len();
    line("ours", conv, n, " converged & flyable".into());
    let side = |f: fn(&Ours) -> f64| -> Vec<f64> {
        rs.iter()
            .filter(|r| r.ours.converged)
            .map(|r| f(&r.ours))
            .collect()
    };
    println!(
        "  {:<10} (the median of each leg's {} timings around CasADi's solves: median {} ms the first time, {} ms the last)",
        "",
        rs.first().map_or(0, |r| r.ours.timings_ms.len()),
        opt(median(&mut side(|o| o.timings_ms[0])), 0),
        opt(
            median(&mut side(|o| o.timings_ms[o.timings_ms.len() - 1])),
            0
        )
    );
    for (k, label) in names.iter().enumerate() {
        let solved: Vec<&Theirs> = rs
            .iter()
            .map(|r| &r.theirs[k])
            .filter(|t| t.success)
            .collect();
        let fly = solved.iter().filter(|t| t.flyable == Some(true)).count();
        let nodes = solved.iter().filter(|t| t.nodes_ok).count();
        line(
            label,
            solved.iter().filter_map(|t| t.ms).collect(),
            solved.len(),
            format!(" ({nodes} within bounds at the nodes, {fly} flyable by our check)"),
        );
    }
    let mut ratios: Vec<f64> = rs.iter().filter_map(|r| r.ratio).collect();
    let rr = range(&ratios);
    println!(
        "  ratio ours/FATROP-cg over {} legs: median {}, range {}",
        ratios.len(),
        opt(median(&mut ratios), 2),
        rr.map_or("-".into(), |(a, b)| format!("{a:.2}–{b:.2}"))
    );
    let diffs: Vec<f64> = rs.iter().filter_map(|r| r.diff).collect();
    let agree = diffs.iter().filter(|d| d.abs() <= 100.0 * TF_AGREE).count();
    let dr = range(&diffs);
    println!(
        "  t_f (ours − FATROP-cg)/FATROP-cg within ±{:.2} %: {agree} of {} legs; range {}",
        100.0 * TF_AGREE,
        diffs.len(),
        dr.map_or("-".into(), |(a, b)| format!("{a:+.3} … {b:+.3} %"))
    );
}

pub(crate) fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

pub(crate) fn range(v: &[f64]) -> Option<(f64, f64)> {
    let lo = v.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    lo.is_finite().then_some((lo, hi))
}

pub(crate) fn opt(v: Option<f64>, prec: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.prec$}"))
}

/// A short status: `ok/flyable` (solved, and flyable by our check), `ok/not_flyable`, or
/// why it was not solved.
pub(crate) fn their_label(t: &Theirs) -> String {
    if !t.success {
        let s = &t.status;
        return if s.contains("Infeasible") {
            "infeasible".into()
        } else if s.contains("Iterations") {
            "iteration_limit".into()
        } else if let Some(f) = s.strip_prefix("flag_") {
            format!("failed (flag {})", f.split('_').next().unwrap_or("?"))
        } else {
            s.chars().take(17).collect()
        };
    }
    match t.flyable {
        Some(true) => "ok/flyable".into(),
        Some(false) => "ok/not_flyable".into(),
        None => "ok".into(),
    }
}
