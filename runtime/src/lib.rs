//! sinew runtime
