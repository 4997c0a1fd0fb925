//! Every guess of a leg is solved on one mesh, the one its CBC path's duration gives
//! (docs/method.md "Both turn directions"): otherwise a shorter guess gets a coarser mesh
//! whose discretised optimum is lower, and guesses are compared on different problems.

use uavmp_gpm::LegOptions;
use uavmp_model::Aircraft;
use uavmp_paths::classes::{LegClass, random_legs};
use uavmp_paths::guess::{GuessKind, build};
use uavmp_pipeline::legs::solve_leg_from;

#[test]
fn the_straight_line_guess_is_solved_on_the_cbc_paths_mesh() {
    let ac = Aircraft::default();
    let opts = LegOptions::default();
    // A TOWO leg of the random study (seed 1): two obtuse end arcs, so the straight line is
    // much shorter than the CBC path.
    let leg = random_legs(LegClass::ALL[5], 1, 1, &ac).pop().unwrap();
    let guess = |kind| build(kind, &leg.from, &leg.to, &leg.obstacles, &ac, None).unwrap();
    let (si, ci) = (guess(GuessKind::Si), guess(GuessKind::Ci));
    let own = opts.mesh_for(si.duration_s()).intervals();
    let cbc = opts.mesh_for(ci.duration_s()).intervals();
    assert!(
        own < cbc,
        "the leg must tell the meshes apart: {own} vs {cbc} intervals"
    );
    let solve = |kind| {
        solve_leg_from(kind, &leg.from, &leg.to, &leg.obstacles, &ac, None, &opts)
            .unwrap()
            .solution
    };
    let (s, c) = (solve(GuessKind::Si), solve(GuessKind::Ci));
    assert!(s.is_converged() && c.is_converged());
    // The mesh solved last (a refinement multiplies the same count by 1.5).
    let k = |n: usize| [n, (n as f64 * 1.5).ceil() as usize];
    let (ks, kc) = (s.gpm.intervals.len(), c.gpm.intervals.len());
    assert!(
        k(cbc).contains(&ks),
        "SI solved on {ks} intervals, CI's mesh has {cbc}"
    );
    assert!(
        k(cbc).contains(&kc),
        "CI solved on {kc} intervals, its mesh has {cbc}"
    );
}
