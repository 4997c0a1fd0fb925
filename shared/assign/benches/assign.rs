//! Stage 2 benchmark (placeholder while the solvers are written).
fn main() {}
