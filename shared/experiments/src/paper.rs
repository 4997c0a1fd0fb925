//! The article's section 6.2 on its scenario: our assignment beside its Table 4 (F of both
//! under our costs) and figures like its Figures 8 (CBC paths), 9 (CBC guesses and optimised
//! trajectories, plan view and altitude) and 10 (course, pitch, speed, α, roll, throttle
//! against time per UAV).

use crate::ExperimentError;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use uavmp_model::{Mission, PAPER_MISSION_JSON, parse_mission};
use uavmp_paths::guess::{GuessKind, build};
use uavmp_paths::mission_graph;
use uavmp_pipeline::{PlanOptions, plan_mission};
use uavmp_plot::{Disc, Figure, Line, Markers, PALETTE, Panel, Shape, write};

/// What the paper experiment wrote.
#[derive(Debug, Clone)]
pub struct PaperReport {
    pub files: Vec<PathBuf>,
    pub our_objective: f64,
    pub article_objective: Option<f64>,
    pub all_legs_converged: bool,
}

fn km(p: &[f64]) -> (f64, f64) {
    (p[0] / 1000.0, p[1] / 1000.0)
}

fn scene(m: &Mission, title: &str) -> Panel {
    let mut p = Panel {
        title: title.into(),
        x_label: "x (east), km".into(),
        y_label: "y (north), km".into(),
        equal_aspect: true,
        ..Panel::default()
    };
    // Each dome: its ground footprint (filled) and its keep-out circle at 4 km altitude.
    for o in &m.obstacles {
        let centre = (o.x_m / 1000.0, o.y_m / 1000.0);
        p.discs.push(Disc {
            centre,
            radius: o.radius_m / 1000.0,
            colour: uavmp_plot::RED,
            filled: true,
        });
        let r4 = o.keep_out_radius(4000.0) / 1000.0;
        if r4 > 0.0 {
            p.discs.push(Disc {
                centre,
                radius: r4,
                colour: uavmp_plot::RED,
                filled: false,
            });
        }
    }
    let at = |s: &uavmp_model::State| (s.x_m / 1000.0, s.y_m / 1000.0);
    for (label, colour, shape, points) in [
        (
            "entry",
            uavmp_plot::RED,
            Shape::Square,
            m.uavs.iter().map(|u| at(&u.entry)).collect(),
        ),
        (
            "exit",
            uavmp_plot::GREEN,
            Shape::Square,
            m.uavs.iter().map(|u| at(&u.exit)).collect(),
        ),
        (
            "target",
            uavmp_plot::PINK,
            Shape::HollowCircle,
            m.targets.iter().map(|t| at(&t.state)).collect::<Vec<_>>(),
        ),
    ] {
        p.markers.push(Markers {
            label: Some(label.into()),
            colour,
            shape,
            points,
        });
    }
    p
}

/// Runs the experiment into `out` (created); `progress(done, total)` as legs finish.
pub fn run_paper(
    out: &Path,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<PaperReport, ExperimentError> {
    std::fs::create_dir_all(out).map_err(|e| ExperimentError::io(out, e))?;
    let m = parse_mission("paper", PAPER_MISSION_JSON)
        .map_err(|e| ExperimentError::Input(e.to_string()))?;
    let r = plan_mission(&m, &PlanOptions::default(), progress)
        .map_err(|e| ExperimentError::Plan(e.to_string()))?;
    let edges = mission_graph(&m);
    let mut files = Vec::new();

    // The mission result itself.
    let result_file = out.join("paper-result.json");
    crate::write_text(
        &result_file,
        &serde_json::to_string_pretty(&r).map_err(|e| ExperimentError::Plan(e.to_string()))?,
    )?;
    files.push(result_file);

    // Table 4 beside ours.
    let mut t = String::from("assignment,uav,targets,cost_s\n");
    for route in &r.assignment.routes {
        let ts: Vec<String> = route.targets.iter().map(|x| x.to_string()).collect();
        writeln!(t, "ours,{},{},{:.6}", route.uav, ts.join(" "), route.cost).unwrap();
    }
    writeln!(t, "ours,sum,,{:.6}", r.assignment.sum).unwrap();
    writeln!(t, "ours,max,,{:.6}", r.assignment.max).unwrap();
    writeln!(t, "ours,F,,{:.6}", r.assignment.objective).unwrap();
    let article = r.article_assignment.clone();
    if let Some(a) = &article {
        for (uav, ts, c) in &a.routes {
            let ts: Vec<String> = ts.iter().map(|x| x.to_string()).collect();
            writeln!(
                t,
                "article,{uav},{},{}",
                ts.join(" "),
                c.map_or(String::new(), |c| format!("{c:.6}"))
            )
            .unwrap();
        }
        for (name, v) in [("sum", a.sum), ("max", a.max), ("F", a.objective)] {
            writeln!(
                t,
                "article,{name},,{}",
                v.map_or(String::new(), |v| format!("{v:.6}"))
            )
            .unwrap();
        }
    }
    let table = out.join("table4.csv");
    crate::write_text(&table, &t)?;
    files.push(table);

    // Figure 8: the CBC paths of the assigned legs.
    let mut fig8 = scene(&m, "CBC paths of the assignment");
    let mut fig9_plan = scene(&m, "CBC guess (dashed) and optimised trajectory");
    let mut fig9_alt = Panel {
        title: "altitude".into(),
        x_label: "t, s".into(),
        y_label: "h, m".into(),
        ..Panel::default()
    };
    let names = [
        "course, deg",
        "pitch, deg",
        "speed, m/s",
        "angle of attack, deg",
        "roll, deg",
        "throttle",
    ];
    let mut fig10: Vec<Panel> = names
        .iter()
        .map(|n| Panel {
            title: n.to_string(),
            x_label: "t, s".into(),
            y_label: n.to_string(),
            ..Panel::default()
        })
        .collect();
    for (ui, u) in m.uavs.iter().enumerate() {
        let colour = PALETTE[ui % PALETTE.len()];
        let mut t0 = 0.0;
        let mut first = true;
        let mut series: Vec<Vec<(f64, f64)>> = vec![Vec::new(); 6];
        let mut alt = Vec::new();
        let mut alt_guess = Vec::new();
        for l in r.legs.iter().filter(|l| l.uav == u.id) {
            let edge = edges
                .iter()
                .find(|e| {
                    e.spec.from.to_string() == l.from
                        && e.spec.to.to_string() == l.to
                        && e.spec.aircraft == u.aircraft
                })
                .ok_or_else(|| {
                    ExperimentError::Plan(format!("no edge for leg {} → {}", l.from, l.to))
                })?;
            let rec = edge.record();
            let label = |s: &str| {
                if first {
                    Some(format!("UAV {} {s}", u.id))
                } else {
                    None
                }
            };
            fig8.lines.push(Line {
                label: label("CBC"),
                ..Line::new(rec.samples.iter().map(|p| km(p)).collect(), colour)
            });
            fig9_plan.lines.push(Line {
                label: None,
                ..Line::new(rec.samples.iter().map(|p| km(p)).collect(), colour).dashed()
            });
            let s = &l.trajectory.samples;
            fig9_plan.lines.push(Line {
                label: label("optimised"),
                ..Line::new(s.state.iter().map(|x| km(x)).collect(), colour)
            });
            let ac = m.aircraft_type(&u.aircraft);
            if let Ok(g) = build(
                GuessKind::Ci,
                &edge.spec.from_state,
                &edge.spec.to_state,
                &m.obstacles,
                &ac,
                edge.result.as_ref().ok(),
            ) {
                alt_guess.extend(g.t_s.iter().zip(&g.states).map(|(t, x)| (t0 + t, x[2])));
            }
            for (k, t) in s.t_s.iter().enumerate() {
                let x = &s.state[k];
                let c = &s.control[k];
                let tt = t0 + t;
                alt.push((tt, x[2]));
                series[0].push((tt, uavmp_paths::geom::wrap_pi(x[5]).to_degrees()));
                series[1].push((tt, x[4].to_degrees()));
                series[2].push((tt, x[3]));
                series[3].push((tt, x[6].to_degrees()));
                series[4].push((tt, x[7].to_degrees()));
                series[5].push((tt, c[2]));
            }
            t0 += l.trajectory.t_f_s;
            first = false;
        }
        fig9_alt.lines.push(Line::new(alt_guess, colour).dashed());
        fig9_alt
            .lines
            .push(Line::new(alt, colour).label(format!("UAV {}", u.id)));
        for (p, pts) in fig10.iter_mut().zip(series) {
            p.lines
                .push(Line::new(pts, colour).label(format!("UAV {}", u.id)));
        }
    }
    for (stem, fig) in [
        (
            "figure8-cbc-paths",
            Figure {
                title: "Figure 8: CBC paths".into(),
                rows: 1,
                cols: 1,
                panels: vec![fig8],
                width: 900,
                height: 900,
            },
        ),
        (
            "figure9-trajectories",
            Figure {
                title: "Figure 9: CBC guesses and optimised trajectories".into(),
                rows: 1,
                cols: 2,
                panels: vec![fig9_plan, fig9_alt],
                width: 1600,
                height: 800,
            },
        ),
        (
            "figure10-states",
            Figure {
                title: "Figure 10: states and controls against time".into(),
                rows: 3,
                cols: 2,
                panels: fig10,
                width: 1400,
                height: 1200,
            },
        ),
    ] {
        let (svg, png) =
            write(&fig, &out.join(stem)).map_err(|e| ExperimentError::Plot(e.to_string()))?;
        files.push(svg);
        files.push(png);
    }
    Ok(PaperReport {
        files,
        our_objective: r.assignment.objective,
        article_objective: article.and_then(|a| a.objective),
        all_legs_converged: r.all_legs_converged,
    })
}
