//! `voltrack eval`: score a tracking result against the synthetic ground truth it was generated from.

use std::path::PathBuf;

use anyhow::Context;

/// Arguments of `voltrack eval`.
#[derive(clap::Args, Debug)]
pub struct EvalArgs {
    /// Truth folder written by the generator (holds `meta.json` and `truth/`).
    #[arg(long, value_name = "DIR")]
    pub truth: PathBuf,
    /// Result folder written by `voltrack track` (holds `joints.csv` and `points.csv`).
    #[arg(long, value_name = "DIR")]
    pub result: PathBuf,
    /// Folder for `errors.csv`, `summary.csv`, `summary.txt` and `plots/` [default: the result folder].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Skip the PNG plots.
    #[arg(long)]
    pub no_plots: bool,
}

/// Evaluates, writes the outputs and prints the summary table to stdout.
pub fn run(args: &EvalArgs) -> anyhow::Result<()> {
    let evaluation = voltrack_eval::evaluate(&args.truth, &args.result).with_context(|| {
        format!(
            "scoring {} against the truth in {}",
            args.result.display(),
            args.truth.display()
        )
    })?;
    let out_dir = args.out.as_ref().unwrap_or(&args.result);
    let written = voltrack_eval::write::write_outputs(&evaluation, out_dir, !args.no_plots)
        .with_context(|| format!("writing the evaluation to {}", out_dir.display()))?;
    tracing::info!(
        errors = %written.errors_csv.display(),
        summary = %written.summary_csv.display(),
        plots = written.plots.len(),
        "evaluation written"
    );
    print!("{}", voltrack_eval::table::format_table(&evaluation));
    let truth_angles = args
        .truth
        .join("truth")
        .join(voltrack_eval::angles::ANGLES_FILE);
    let result_angles = args.result.join(voltrack_eval::angles::ANGLES_FILE);
    if truth_angles.exists() && result_angles.exists() {
        let scores = voltrack_eval::angles::score_angles(&truth_angles, &result_angles)?;
        let path = out_dir.join(voltrack_eval::angles::ANGLE_SCORES_FILE);
        voltrack_eval::angles::write_angle_scores(&scores, &path)?;
        println!("\njoint angles (RMSE against {}):", truth_angles.display());
        print!("{}", voltrack_eval::angles::format_angle_table(&scores));
    } else {
        println!(
            "\nno joint angles scored: {} or {} is missing",
            truth_angles.display(),
            result_angles.display()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser, Debug)]
    struct Cli {
        #[command(flatten)]
        eval: EvalArgs,
    }

    #[test]
    fn parses_flags_and_defaults() {
        let cli = Cli::try_parse_from(["eval", "--truth", "t", "--result", "r"]).unwrap();
        assert_eq!(cli.eval.truth, PathBuf::from("t"));
        assert_eq!(cli.eval.result, PathBuf::from("r"));
        assert_eq!(cli.eval.out, None);
        assert!(!cli.eval.no_plots);
        let cli = Cli::try_parse_from([
            "eval",
            "--truth",
            "t",
            "--result",
            "r",
            "--out",
            "o",
            "--no-plots",
        ])
        .unwrap();
        assert_eq!(cli.eval.out, Some(PathBuf::from("o")));
        assert!(cli.eval.no_plots);
        assert!(Cli::try_parse_from(["eval", "--truth", "t"]).is_err());
    }

    #[test]
    fn writes_outputs_into_the_result_folder_by_default() {
        let dir = tempfile::tempdir().unwrap();
        let truth = dir.path().join("truth");
        let result = dir.path().join("result");
        std::fs::create_dir_all(truth.join("truth")).unwrap();
        std::fs::create_dir_all(&result).unwrap();
        let meta = r#"{"character":"T","height_m":1.5,"fps":30,"frames":2,"joints":["Hips"]}"#;
        std::fs::write(truth.join("meta.json"), meta).unwrap();
        let joints = "frame,time,joint,x,y,z\n0,0,Hips,0,1,0\n1,0.0333333,Hips,0,1,0.01\n";
        std::fs::write(truth.join("truth/joints.csv"), joints).unwrap();
        let points = "frame,time,joint,point,x,y,z\n0,0,Hips,a,0,1,0.1\n0,0,Hips,b,0,1,-0.1\n\
                      1,0.0333333,Hips,a,0,1,0.11\n1,0.0333333,Hips,b,0,1,-0.09\n";
        std::fs::write(truth.join("truth/points.csv"), points).unwrap();
        std::fs::write(
            result.join("joints.csv"),
            joints.replace(",0,1,", ",0.002,1,"),
        )
        .unwrap();
        let result_points = "frame,time,joint,point,x,y,z,snap_distance\n\
                             0,0,Hips,a,0,1,0.1,0\n0,0,Hips,b,0,1,-0.1,0\n\
                             1,0.0333333,Hips,a,0,1,0.11,0\n1,0.0333333,Hips,b,0,1,-0.09,0\n";
        std::fs::write(result.join("points.csv"), result_points).unwrap();

        let args = EvalArgs {
            truth,
            result: result.clone(),
            out: None,
            no_plots: true,
        };
        run(&args).unwrap();
        let summary = std::fs::read_to_string(result.join("summary.txt")).unwrap();
        assert!(summary.contains("Hips"), "{summary}");
        let errors = std::fs::read_to_string(result.join("errors.csv")).unwrap();
        assert!(
            errors
                .lines()
                .nth(1)
                .unwrap()
                .starts_with("0,0.000000,Hips,2.000000,")
        );
        assert!(!result.join("plots").exists());

        let missing = EvalArgs {
            truth: dir.path().join("nowhere"),
            result,
            out: None,
            no_plots: true,
        };
        let message = format!("{:#}", run(&missing).unwrap_err());
        assert!(message.contains("nowhere"), "{message}");
    }
}
