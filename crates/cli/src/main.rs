//! The `voltrack` command-line tool.
fn main() {}
