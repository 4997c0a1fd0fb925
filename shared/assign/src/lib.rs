//! Stage 2: the MBMTSP assignment (placeholder, being written).
