//! The `voltrack` command-line tool.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod commands;
mod progress;

/// Track joint centres through volumetric motion-capture mesh sequences.
#[derive(Parser, Debug)]
#[command(name = "voltrack", version, about)]
struct Cli {
    /// More log output (-v info, -vv debug); `RUST_LOG` overrides.
    #[arg(long, short, action = clap::ArgAction::Count, global = true)]
    verbose: u8,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Track joints through a mesh sequence.
    Track(commands::track::TrackArgs),
    /// Generate a small built-in sequence, track it and print a summary.
    Demo(commands::demo::DemoArgs),
    /// Find the vertex pair around each joint from approximate joint centres.
    Calibrate(commands::calibrate::CalibrateArgs),
    /// Make a capture-like sequence with ground truth from a rigged glTF character.
    Synth(commands::synth::SynthArgs),
    /// Score a tracking result against ground truth: errors, summary, plots.
    Eval(commands::eval::EvalArgs),
    /// Generate, track and score the standard matrix of cases; print the accuracy table.
    Report(commands::report::ReportArgs),
    /// Show a sequence, its results and truth in the browser; pick calibration pairs by clicking.
    View(commands::view::ViewArgs),
}

fn init_logging(verbose: u8) {
    use tracing_subscriber::EnvFilter;
    let level = match verbose {
        0 => "warn",
        1 => "info",
        _ => "debug",
    };
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(level));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .with_ansi(std::env::var_os("NO_COLOR").is_none())
        .without_time()
        .try_init();
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    init_logging(cli.verbose);
    let result = match &cli.command {
        Command::Track(args) => commands::batch::run(args),
        Command::Demo(args) => commands::demo::run(args),
        Command::Calibrate(args) => commands::calibrate::run(args),
        Command::Synth(args) => commands::synth::run(args),
        Command::Eval(args) => commands::eval::run(args),
        Command::Report(args) => commands::report::run(args),
        Command::View(args) => commands::view::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::FAILURE
        }
    }
}
