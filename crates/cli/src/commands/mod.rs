//! One module per subcommand.

pub mod batch;
pub mod calibrate;
pub mod demo;
pub mod eval;
pub mod export;
pub mod report;
pub mod spilled;
pub mod synth;
pub mod track;
pub mod view;
