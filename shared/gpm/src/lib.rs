//! Stage 3: generic GPM solver (placeholder, being written).
