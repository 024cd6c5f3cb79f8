//! Integration tests for infogive live in this package's `tests/` folder.
