//! Shared helpers for the examples, tests and benches.
