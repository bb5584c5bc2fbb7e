//! The written outputs: CSVs parse back to the evaluation, the table is stable, the plots are real PNGs.

mod common;

use common::{Scene, folders, folders_split};
use voltrack_eval::write::{ERRORS_HEADER, SUMMARY_HEADER, write_outputs};
use voltrack_eval::{evaluate, table::format_table};

fn read_csv(path: &std::path::Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut reader = csv::Reader::from_path(path).unwrap();
    let header = reader
        .headers()
        .unwrap()
        .iter()
        .map(str::to_string)
        .collect();
    let rows = reader
        .records()
        .map(|r| r.unwrap().iter().map(str::to_string).collect())
        .collect();
    (header, rows)
}

fn growing_offset(frame: usize, joint: usize) -> [f64; 3] {
    // Joint-dependent, slowly growing error so the table has distinct numbers.
    let mm = 2.0 + joint as f64 + 0.25 * frame as f64;
    [mm / 1000.0, 0.0, 0.0]
}

fn point_offset(frame: usize, joint: usize) -> [f64; 3] {
    // Larger than the joint error and alternating in sign, so points and centres differ.
    let mm = 5.0 + 2.0 * joint as f64 + 0.5 * frame as f64;
    let sign = if frame.is_multiple_of(2) { 1.0 } else { -1.0 };
    [0.0, sign * mm / 1000.0, 0.0]
}

#[test]
fn csv_outputs_parse_back() {
    let scene = Scene::small();
    let dir = folders(&scene, growing_offset);
    let eval = evaluate(&dir.path().join("truth_root"), &dir.path().join("result")).unwrap();
    let out = dir.path().join("out");
    let written = write_outputs(&eval, &out, false).unwrap();
    assert!(written.plots.is_empty());

    let (header, rows) = read_csv(&written.errors_csv);
    assert_eq!(header, ERRORS_HEADER);
    assert_eq!(rows.len(), scene.frames * scene.joints.len());
    for (row, e) in rows.iter().zip(&eval.errors) {
        assert_eq!(row[0].parse::<usize>().unwrap(), e.frame);
        assert_eq!(row[2], eval.joints[e.joint]);
        let mm: f64 = row[3].parse().unwrap();
        assert!((mm - e.joint_error_mm).abs() < 1e-6);
        let pct: f64 = row[6].parse().unwrap();
        assert!((pct - e.joint_error_mm / 1600.0 * 100.0).abs() < 1e-6);
        assert!((row[4].parse::<f64>().unwrap() - e.point_a_error_mm).abs() < 1e-6);
        assert!((row[5].parse::<f64>().unwrap() - e.point_b_error_mm).abs() < 1e-6);
    }

    let (header, rows) = read_csv(&written.summary_csv);
    assert_eq!(header, SUMMARY_HEADER);
    assert_eq!(rows.len(), 2 * (scene.joints.len() + 1));
    let last = rows.last().unwrap();
    assert_eq!(last[0], "(all)");
    assert_eq!(last[1], "surface");
    assert_eq!(
        last[2].parse::<usize>().unwrap(),
        eval.overall.surface.count
    );
    let rmse: f64 = last[3].parse().unwrap();
    assert!((rmse - eval.overall.surface.rmse_mm).abs() < 1e-6);
    let growth: f64 = last[10].parse().unwrap();
    assert!((growth - eval.overall.surface.growth_ratio).abs() < 1e-6);

    let table = std::fs::read_to_string(&written.table_txt).unwrap();
    assert_eq!(table, format_table(&eval));

    // No temporary files are left behind.
    let names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.ends_with(".tmp")), "{names:?}");
}

#[test]
fn text_table_snapshot() {
    let scene = Scene::small();
    let dir = folders_split(&scene, &growing_offset, &point_offset);
    let eval = evaluate(&dir.path().join("truth_root"), &dir.path().join("result")).unwrap();
    insta::assert_snapshot!(format_table(&eval));
}

#[test]
fn plots_are_pngs_with_drawn_lines_and_text() {
    let scene = Scene::small();
    let dir = folders_split(&scene, &growing_offset, &point_offset);
    let eval = evaluate(&dir.path().join("truth_root"), &dir.path().join("result")).unwrap();
    let out = dir.path().join("out");
    let written = write_outputs(&eval, &out, true).unwrap();
    assert_eq!(written.plots.len(), scene.joints.len() + 1);
    assert!(written.plots[0].ends_with("plots/overview.png"));
    assert!(written.plots[1].ends_with("plots/joint_00_Hips.png"));

    for path in &written.plots {
        let decoder =
            png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
        let mut reader = decoder.read_info().unwrap();
        let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut pixels).unwrap();
        assert_eq!((info.width, info.height), (960, 540));
        let rgb = &pixels[..info.buffer_size()];
        // The caption (text) sits in the top 40 rows: some of it must be dark.
        let caption_dark = rgb[..960 * 40 * 3]
            .chunks(3)
            .filter(|p| p.iter().all(|c| *c < 100))
            .count();
        assert!(caption_dark > 100, "{}: caption not drawn", path.display());
        // The joint-centre line colour (31, 119, 180) must appear.
        let blue = rgb
            .chunks(3)
            .filter(|p| p[0] < 60 && (100..140).contains(&p[1]) && p[2] > 160)
            .count();
        assert!(blue > 200, "{}: line not drawn ({blue} px)", path.display());
    }
}
