//! Shared helpers for infogive benchmarks.
