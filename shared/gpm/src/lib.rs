//! Stage 3 (SPEC.md "Stage 3: GPM"): a generic Gauss pseudospectral transcription of
//! free-final-time optimal control problems on a multi-interval mesh, solved by SQP over
//! Clarabel QPs, plus the aircraft leg problem, its initial guesses and its verification.

pub mod lg;
