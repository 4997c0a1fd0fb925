//! The study's tables and figures (Table 5, Figures 11 and 12), computed from the samples
//! alone.

use super::Sample;
use crate::ExperimentError;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use uavmp_paths::guess::GuessKind;
use uavmp_plot::{Figure, Line, Markers, PALETTE, Panel, Shape, write};

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// t_f within this of the best optimum found for a leg counts as reaching it (docs/prototype-notes.md:
/// solvers land up to 0.04 s apart on these flat optima).
pub const BEST_TOLERANCE_S: f64 = 0.1;

/// The three tables and two figures, from the samples alone, with the classes in the order of
/// `classes` (those without samples left out).
pub fn write_tables(
    out: &Path,
    samples: &[Sample],
    classes: &[&str],
) -> Result<Vec<PathBuf>, ExperimentError> {
    let guesses: Vec<String> = {
        let mut g: Vec<String> = Vec::new();
        for k in GuessKind::ALL {
            if samples.iter().any(|s| s.guess == k.name()) {
                g.push(k.name().to_string());
            }
        }
        g
    };
    let classes: Vec<String> = classes
        .iter()
        .map(|c| c.to_string())
        .filter(|c| samples.iter().any(|s| &s.class == c))
        .collect();
    let mut files = Vec::new();

    // Table 5: computation time per path segment.
    let mut t5 = String::from("method,mean_ms,median_ms,samples\n");
    for g in &guesses {
        let v: Vec<f64> = samples
            .iter()
            .filter(|s| &s.guess == g)
            .map(|s| s.guess_ms)
            .collect();
        writeln!(
            t5,
            "{},{:.4},{:.4},{}",
            g.to_uppercase(),
            mean(&v),
            median(&v),
            v.len()
        )
        .unwrap();
    }
    let gpm_ci: Vec<f64> = samples
        .iter()
        .filter(|s| s.guess == "ci")
        .map(|s| s.gpm_ms)
        .collect();
    writeln!(
        t5,
        "GPM from CI,{:.4},{:.4},{}",
        mean(&gpm_ci),
        median(&gpm_ci),
        gpm_ci.len()
    )
    .unwrap();
    let f = out.join("table5.csv");
    crate::write_text(&f, &t5)?;
    files.push(f);

    // The flown trajectories from CI, per class.
    let mut fl = String::from(
        "class,legs,converged,not_flyable,end_error_median_m,end_error_max_m,end_speed_error_max_mps,worst_bound_share_max,sample_error_max_m,sample_speed_error_max_mps,gpm_median_ms,gpm_mean_ms\n",
    );
    let mut groups: Vec<(String, Vec<&Sample>)> = classes
        .iter()
        .map(|c| {
            let v = samples
                .iter()
                .filter(|s| s.guess == "ci" && &s.class == c)
                .collect();
            (c.clone(), v)
        })
        .collect();
    groups.push((
        "all".into(),
        samples.iter().filter(|s| s.guess == "ci").collect(),
    ));
    for (c, v) in groups.iter().filter(|(_, v)| !v.is_empty()) {
        let col = |f: fn(&Sample) -> f64| -> Vec<f64> {
            v.iter().map(|s| f(s)).filter(|x| x.is_finite()).collect()
        };
        let max = |x: Vec<f64>| x.into_iter().fold(f64::NAN, f64::max);
        writeln!(
            fl,
            "{c},{},{},{},{:.3},{:.3},{:.4},{:.5},{:.5},{:.6},{:.1},{:.1}",
            v.len(),
            v.iter().filter(|s| s.converged()).count(),
            v.iter().filter(|s| s.status == "not_flyable").count(),
            median(&col(|s| s.end_error_m)),
            max(col(|s| s.end_error_m)),
            max(col(|s| s.end_speed_error_mps)),
            max(col(|s| s.worst_bound_share)),
            max(col(|s| s.sample_error_m)),
            max(col(|s| s.sample_speed_error_mps)),
            median(&col(|s| s.gpm_ms)),
            mean(&col(|s| s.gpm_ms)),
        )
        .unwrap();
    }
    let f = out.join("flown.csv");
    crate::write_text(&f, &fl)?;
    files.push(f);

    // Best optimum per leg.
    let mut best: BTreeMap<usize, f64> = BTreeMap::new();
    for s in samples.iter().filter(|s| s.converged()) {
        let b = best.entry(s.leg).or_insert(f64::INFINITY);
        *b = b.min(s.t_f_s);
    }
    // Figure 11: estimated length / optimised length; Figure 12: share reaching the best.
    let mut f11 = String::from("class,method,mean_ratio,median_ratio,legs\n");
    let mut f12 = String::from("class,method,reached_best,legs,share,converged\n");
    let mut ratio_lines: Vec<Line> = Vec::new();
    let mut share_lines: Vec<Line> = Vec::new();
    for (gi, g) in guesses.iter().enumerate() {
        let mut rp = Vec::new();
        let mut sp = Vec::new();
        for (ci, c) in classes.iter().enumerate() {
            let sel: Vec<&Sample> = samples
                .iter()
                .filter(|s| &s.class == c && &s.guess == g)
                .collect();
            let ratios: Vec<f64> = sel
                .iter()
                .filter(|s| s.converged() && s.flown_length_m > 0.0 && s.guess_length_m.is_finite())
                .map(|s| s.guess_length_m / s.flown_length_m)
                .collect();
            let reached = sel
                .iter()
                .filter(|s| {
                    s.converged()
                        && best
                            .get(&s.leg)
                            .is_some_and(|b| s.t_f_s <= b + BEST_TOLERANCE_S)
                })
                .count();
            let conv = sel.iter().filter(|s| s.converged()).count();
            let share = if sel.is_empty() {
                f64::NAN
            } else {
                reached as f64 / sel.len() as f64
            };
            writeln!(
                f11,
                "{c},{},{:.6},{:.6},{}",
                g.to_uppercase(),
                mean(&ratios),
                median(&ratios),
                ratios.len()
            )
            .unwrap();
            writeln!(
                f12,
                "{c},{},{reached},{},{share:.6},{conv}",
                g.to_uppercase(),
                sel.len()
            )
            .unwrap();
            rp.push((ci as f64, mean(&ratios)));
            sp.push((ci as f64, share));
        }
        let colour = PALETTE[gi % PALETTE.len()];
        ratio_lines.push(Line::new(rp, colour).label(g.to_uppercase()));
        share_lines.push(Line::new(sp, colour).label(g.to_uppercase()));
    }
    for (name, text) in [("figure11.csv", &f11), ("figure12.csv", &f12)] {
        let f = out.join(name);
        crate::write_text(&f, text)?;
        files.push(f);
    }
    let panel = |title: &str, y: &str, lines: Vec<Line>, y_range: Option<(f64, f64)>| {
        let markers = lines
            .iter()
            .map(|l| Markers {
                label: None,
                colour: l.colour,
                shape: Shape::Circle,
                points: l.points.clone(),
            })
            .collect();
        Panel {
            title: title.into(),
            x_label: "scenario class".into(),
            y_label: y.into(),
            lines,
            markers,
            x_categories: Some(classes.clone()),
            y_range,
            ..Panel::default()
        }
    };
    for (stem, title, p) in [
        (
            "figure11-length-ratio",
            "Figure 11: estimated length / optimised trajectory length",
            panel("mean ratio per class", "ratio", ratio_lines, None),
        ),
        (
            "figure12-reach-optimum",
            "Figure 12: share of legs reaching the best optimum found",
            panel("share per class", "share", share_lines, Some((0.0, 1.05))),
        ),
    ] {
        let (svg, png) = write(
            &Figure {
                title: title.into(),
                rows: 1,
                cols: 1,
                panels: vec![p],
                width: 1000,
                height: 650,
            },
            &out.join(stem),
        )
        .map_err(|e| ExperimentError::Plot(e.to_string()))?;
        files.push(svg);
        files.push(png);
    }
    Ok(files)
}
