//! PNG charts of error over frames: one per joint (joint centre and points a and b) and an overview
//! (mean and maximum over joints). Text is drawn with a bundled DejaVu Sans, so no system fonts or
//! fontconfig are needed.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::prelude::*;
use plotters::style::FontStyle;

/// A line colour (plotters' RGB colour), for callers that do not use plotters.
pub use plotters::style::RGBColor as Colour;

use crate::error::EvalError;
use crate::evaluate::Evaluation;
use crate::write::write_atomic;

/// Chart size in pixels.
const SIZE_PX: (u32, u32) = (960, 540);
/// Font family name the bundled font is registered under.
const FONT: &str = "sans-serif";
static FONT_BYTES: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");

/// One line of a chart: legend label, colour and `(frame, error_mm)` points.
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Line colour.
    pub colour: RGBColor,
    /// `(frame, error_mm)` points in frame order.
    pub points: Vec<(f64, f64)>,
}

/// File name of the overview chart.
pub const OVERVIEW_FILE: &str = "overview.png";

/// Draws the overview and one chart per joint into `dir` (created if needed); returns the files written.
pub fn write_plots(evaluation: &Evaluation, dir: &Path) -> Result<Vec<PathBuf>, EvalError> {
    std::fs::create_dir_all(dir).map_err(|e| EvalError::io(dir, e))?;
    let mut written = Vec::with_capacity(evaluation.joints.len() + 1);

    let overview = dir.join(OVERVIEW_FILE);
    let title = format!(
        "{}: error over frames, all {} joints",
        evaluation.meta.character,
        evaluation.joints.len()
    );
    write_chart(&overview, &title, &overview_series(evaluation))?;
    written.push(overview);

    for (index, joint) in evaluation.joints.iter().enumerate() {
        let path = dir.join(joint_file_name(index, joint));
        let errors: Vec<_> = evaluation.joint_errors(index).collect();
        let line =
            |label: &str, colour: RGBColor, pick: fn(&crate::JointFrameError) -> f64| Series {
                label: label.to_string(),
                colour,
                points: errors.iter().map(|e| (e.frame as f64, pick(e))).collect(),
            };
        // Later series draw on top; the joint centre matters most, so it goes last.
        let series = [
            line("surface point a", RGBColor(255, 127, 14), |e| {
                e.point_a_error_mm
            }),
            line("surface point b", RGBColor(44, 160, 44), |e| {
                e.point_b_error_mm
            }),
            line("joint centre", RGBColor(31, 119, 180), |e| e.joint_error_mm),
        ];
        let title = format!("{}: {joint}", evaluation.meta.character);
        write_chart(&path, &title, &series)?;
        written.push(path);
    }
    Ok(written)
}

/// `joint_<index>_<name>.png`, the name reduced to characters safe in any file system; the index keeps
/// names that reduce to the same text apart.
pub fn joint_file_name(index: usize, joint: &str) -> String {
    let safe: String = joint
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("joint_{index:02}_{safe}.png")
}

/// Mean and maximum over joints, per frame, of the joint-centre and surface-point errors.
fn overview_series(evaluation: &Evaluation) -> Vec<Series> {
    let per_frame = evaluation.joints.len().max(1);
    let mut centre_mean = Vec::new();
    let mut centre_max = Vec::new();
    let mut surface_mean = Vec::new();
    let mut surface_max = Vec::new();
    for chunk in evaluation.errors.chunks(per_frame) {
        let Some(first) = chunk.first() else { continue };
        let x = first.frame as f64;
        let n = chunk.len() as f64;
        let centre = chunk.iter().map(|e| e.joint_error_mm);
        let surface = chunk
            .iter()
            .flat_map(|e| [e.point_a_error_mm, e.point_b_error_mm]);
        centre_mean.push((x, centre.clone().sum::<f64>() / n));
        centre_max.push((x, centre.fold(0.0, f64::max)));
        surface_mean.push((x, surface.clone().sum::<f64>() / (2.0 * n)));
        surface_max.push((x, surface.fold(0.0, f64::max)));
    }
    // Maxima first and means last so the means draw on top.
    vec![
        Series {
            label: "surface point, max".into(),
            colour: RGBColor(252, 174, 145),
            points: surface_max,
        },
        Series {
            label: "joint centre, max".into(),
            colour: RGBColor(158, 202, 225),
            points: centre_max,
        },
        Series {
            label: "surface point, mean".into(),
            colour: RGBColor(214, 39, 40),
            points: surface_mean,
        },
        Series {
            label: "joint centre, mean".into(),
            colour: RGBColor(31, 119, 180),
            points: centre_mean,
        },
    ]
}

fn ensure_font() -> bool {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    *REGISTERED
        .get_or_init(|| plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES).is_ok())
}

/// Draws `series` as a line chart of error (mm) over frame and writes it to `path` as PNG.
pub fn write_chart(path: &Path, title: &str, series: &[Series]) -> Result<(), EvalError> {
    write_line_chart(path, title, ("frame", "error (mm)"), series)
}

/// Draws `series` as a line chart with these axis titles (x, y) and writes it to `path` as PNG.
/// The y axis spans the data and 0, plus at least one unit.
pub fn write_line_chart(
    path: &Path,
    title: &str,
    axes: (&str, &str),
    series: &[Series],
) -> Result<(), EvalError> {
    write_line_chart_with_spans(path, title, axes, series, &Spans::default())
}

/// Stretches of the x axis shaded behind the lines, with one legend entry
/// (the frames a tracker flagged as unsure, say).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Spans {
    /// Legend text.
    pub label: String,
    /// `(start, end)` along x, in order.
    pub ranges: Vec<(f64, f64)>,
}

/// The shade of [`Spans`]: a light orange that no line colour is.
pub const SPAN_COLOUR: Colour = RGBColor(253, 224, 190);

/// [`write_line_chart`] with `spans` shaded behind the lines.
///
/// # Errors
/// As [`write_line_chart`].
pub fn write_line_chart_with_spans(
    path: &Path,
    title: &str,
    axes: (&str, &str),
    series: &[Series],
    spans: &Spans,
) -> Result<(), EvalError> {
    let fail = |what: String| EvalError::Plot {
        path: path.to_path_buf(),
        what,
    };
    if !ensure_font() {
        return Err(fail("the bundled font could not be loaded".into()));
    }
    let (width, height) = SIZE_PX;
    let mut pixels = vec![0u8; width as usize * height as usize * 3];
    draw(&mut pixels, title, axes, series, spans).map_err(fail)?;

    write_atomic(path, |out| {
        let mut encoder = png::Encoder::new(out, width, height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(std::io::Error::other)?;
        writer
            .write_image_data(&pixels)
            .map_err(std::io::Error::other)?;
        writer.finish().map_err(std::io::Error::other)
    })
}

fn draw(
    pixels: &mut [u8],
    title: &str,
    axes: (&str, &str),
    series: &[Series],
    spans: &Spans,
) -> Result<(), String> {
    let text = |e: &dyn std::fmt::Display| e.to_string();
    let all = series.iter().flat_map(|s| s.points.iter());
    let (x_min, x_max) = all
        .clone()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.0), hi.max(p.0))
        });
    let (x_min, x_max) = if x_min.is_finite() && x_max > x_min {
        (x_min, x_max)
    } else {
        let x = if x_min.is_finite() { x_min } else { 0.0 };
        (x, x + 1.0)
    };
    // At least 1 unit of axis so a zero-error chart still has a readable scale.
    let y_max = all.clone().map(|p| p.1).fold(1.0, f64::max) * 1.08;
    let y_min = all.map(|p| p.1).fold(0.0, f64::min) * 1.08;

    // Whole frames; seconds over a short take need a decimal.
    let x_decimals = if x_max - x_min < 20.0 { 1 } else { 0 };
    let root = BitMapBackend::with_buffer(pixels, SIZE_PX).into_drawing_area();
    root.fill(&WHITE).map_err(|e| text(&e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, 24))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(64)
        .build_cartesian_2d(x_min..x_max, y_min..y_max)
        .map_err(|e| text(&e))?;
    chart
        .configure_mesh()
        .x_desc(axes.0)
        .x_label_formatter(&|x| format!("{x:.x_decimals$}"))
        .y_desc(axes.1)
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 17))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| text(&e))?;
    if !spans.ranges.is_empty() {
        let shade = SPAN_COLOUR.filled();
        chart
            .draw_series(
                spans
                    .ranges
                    .iter()
                    .map(|&(a, b)| Rectangle::new([(a, y_min), (b, y_max)], shade)),
            )
            .map_err(|e| text(&e))?
            .label(spans.label.clone())
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 24, y + 6)], shade));
    }
    for s in series {
        let colour = s.colour;
        chart
            .draw_series(LineSeries::new(
                s.points.iter().copied(),
                colour.stroke_width(2),
            ))
            .map_err(|e| text(&e))?
            .label(s.label.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(3))
            });
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font((FONT, 15))
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(160, 160, 160))
        .draw()
        .map_err(|e| text(&e))?;
    root.present().map_err(|e| text(&e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pixels of a drawn chart that are exactly the span shade.
    fn shaded_pixels(spans: &Spans) -> usize {
        assert!(ensure_font());
        let (width, height) = SIZE_PX;
        let mut pixels = vec![0u8; width as usize * height as usize * 3];
        let line = Series {
            label: "angle".into(),
            colour: RGBColor(31, 119, 180),
            points: (0..=100)
                .map(|i| (f64::from(i) * 0.1, f64::from(i)))
                .collect(),
        };
        draw(
            &mut pixels,
            "chart",
            ("time (s)", "angle (°)"),
            &[line],
            spans,
        )
        .unwrap();
        let RGBColor(r, g, b) = SPAN_COLOUR;
        pixels.chunks(3).filter(|p| p == &[r, g, b]).count()
    }

    #[test]
    fn spans_are_shaded_behind_the_lines_and_only_where_given() {
        assert_eq!(shaded_pixels(&Spans::default()), 0);
        let one = shaded_pixels(&Spans {
            label: "flagged".into(),
            ranges: vec![(2.0, 3.0)],
        });
        let two = shaded_pixels(&Spans {
            label: "flagged".into(),
            ranges: vec![(2.0, 3.0), (6.0, 8.0)],
        });
        // A tenth of the plot's width is thousands of pixels; three tenths about three times as many.
        assert!(one > 2_000, "{one}");
        assert!(two > 2 * one, "{one} {two}");
    }
}
