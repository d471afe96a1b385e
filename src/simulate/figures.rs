//! The seed's four figures (§5), drawn with plotters into PNG files.
//!
//! 1. desired vs actual effector position;
//! 2. the normalised error (distance left to the target, and the tracking errors);
//! 3. commanded vs measured joint angles;
//! 4. joint velocities with the model's speed limits.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::prelude::*;

use super::run::Simulation;
use crate::kinematics::forward;
use crate::motion::AxisAngle;

/// The font every figure uses, shipped with the source (DejaVu Sans, see `assets/fonts`).
const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
const FONT_FAMILY: &str = "sans-serif";
/// Lines carry at most this many points; longer traces are decimated for drawing only.
const MAX_POINTS: usize = 4000;
/// One colour per joint or per axis (the "tab10" colours).
const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];
const LIMIT_COLOR: RGBColor = RGBColor(110, 110, 110);

/// A figure could not be drawn.
#[derive(Debug, thiserror::Error)]
#[error("drawing {path}: {message}")]
pub struct FigureError {
    /// The file being drawn.
    pub path: PathBuf,
    /// What went wrong.
    pub message: String,
}

/// The file names of the four figures, in the seed's order.
pub const FIGURE_FILES: [&str; 4] =
    ["effector_position.png", "error.png", "joint_angles.png", "joint_velocities.png"];

struct Line {
    label: String,
    color: RGBColor,
    dashed: bool,
    points: Vec<(f64, f64)>,
}

struct Panel {
    title: String,
    y_label: String,
    lines: Vec<Line>,
}

fn line(label: impl Into<String>, color: RGBColor, dashed: bool, points: Vec<(f64, f64)>) -> Line {
    Line { label: label.into(), color, dashed, points }
}

/// Draws the four figures into `dir` and returns their paths.
pub fn draw_figures(sim: &Simulation, dir: &Path) -> Result<Vec<PathBuf>, FigureError> {
    register_font();
    let stride = sim.trace.len().div_ceil(MAX_POINTS).max(1);
    let rows: Vec<_> = sim.trace.iter().step_by(stride).collect();
    let t_f = sim.request.duration;
    let dt = sim.request.dt;
    let series = |f: &dyn Fn(&super::run::TraceRow) -> f64| -> Vec<(f64, f64)> {
        rows.iter().map(|r| (r.t, f(r))).collect()
    };

    let axes = ["x", "y", "z"];
    let mut position = Vec::new();
    for (k, name) in axes.iter().enumerate() {
        position.push(line(format!("{name} actual"), COLORS[k], false, series(&|r| r.actual[k])));
        position.push(line(format!("{name} desired"), COLORS[k], true, series(&|r| r.desired[k])));
    }

    let model = sim.request.model;
    let target = *sim.trajectory.target();
    let start_distance = (target.position - sim.trajectory.start().position).norm();
    let start_angle = sim.trajectory.rotation().angle;
    let mut remaining = Vec::new();
    if start_distance > 1e-9 {
        remaining.push(line(
            "position |x_f − x| / |x_f − x_i|",
            COLORS[0],
            false,
            series(&|r| (target.position - r.actual).norm() / start_distance),
        ));
    }
    if start_angle > 1e-9 {
        remaining.push(line(
            "orientation θ(R_f, R) / θ(R_f, R_i)",
            COLORS[1],
            false,
            series(&|r| {
                AxisAngle::between(&forward(&model, &r.q).rotation, &target.rotation).angle / start_angle
            }),
        ));
    }
    let tracking = vec![
        line("|e_p| (mm)", COLORS[0], false, series(&|r| r.position_error * 1e3)),
        line("|e_o| (mrad)", COLORS[1], false, series(&|r| r.orientation_error * 1e3)),
    ];

    let mut angles = Vec::new();
    let mut speeds = Vec::new();
    for (j, color) in COLORS.iter().enumerate() {
        angles.push(line(format!("q{} measured", j + 1), *color, false, series(&|r| r.q[j])));
        angles.push(line(format!("q{} commanded", j + 1), *color, true, series(&|r| r.commanded(dt)[j])));
        speeds.push(line(format!("q̇{}", j + 1), *color, false, series(&|r| r.qdot[j])));
    }
    let t_end = rows.last().map_or(t_f, |r| r.t).max(t_f);
    let mut limits: Vec<f64> = model.limits().speed_max.to_vec();
    limits.sort_by(f64::total_cmp);
    limits.dedup();
    for (k, limit) in limits.iter().enumerate() {
        let label = if k == 0 { "speed limits ±".to_owned() } else { String::new() };
        speeds.push(line(label.clone(), LIMIT_COLOR, true, vec![(0.0, *limit), (t_end, *limit)]));
        speeds.push(line(String::new(), LIMIT_COLOR, true, vec![(0.0, -limit), (t_end, -limit)]));
    }

    let figures = [
        vec![Panel {
            title: "Effector position: desired (dashed) and actual".into(),
            y_label: "position (m)".into(),
            lines: position,
        }],
        vec![
            Panel {
                title: "Normalised error: what is left of the move".into(),
                y_label: "normalised error".into(),
                lines: remaining,
            },
            Panel { title: "Tracking error".into(), y_label: "error".into(), lines: tracking },
        ],
        vec![Panel {
            title: "Joint angles: commanded (dashed) and measured".into(),
            y_label: "angle (rad)".into(),
            lines: angles,
        }],
        vec![Panel {
            title: format!("Joint velocities ({} speed limits dashed)", model.name()),
            y_label: "velocity (rad/s)".into(),
            lines: speeds,
        }],
    ];
    let mut paths = Vec::new();
    for (name, panels) in FIGURE_FILES.iter().zip(figures.iter()) {
        let path = dir.join(name);
        draw(&path, panels, t_f, t_end).map_err(|message| FigureError { path: path.clone(), message })?;
        paths.push(path);
    }
    Ok(paths)
}

fn register_font() {
    static REGISTERED: OnceLock<()> = OnceLock::new();
    REGISTERED.get_or_init(|| {
        // The font is compiled in and known to parse; a failure would only lose the labels.
        let _ = plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT);
    });
}

fn y_range(lines: &[Line]) -> (f64, f64) {
    let (lo, hi) = lines
        .iter()
        .flat_map(|l| l.points.iter().map(|p| p.1))
        .filter(|y| y.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), y| (lo.min(y), hi.max(y)));
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.06).max(1e-6 * hi.abs().max(lo.abs())).max(1e-9);
    (lo - pad, hi + pad)
}

fn draw(path: &Path, panels: &[Panel], t_f: f64, t_end: f64) -> Result<(), String> {
    let height = 560 * panels.len() as u32;
    let root = BitMapBackend::new(path, (1100, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let areas = root.split_evenly((panels.len(), 1));
    for (panel, area) in panels.iter().zip(areas.iter()) {
        let (y0, y1) = y_range(&panel.lines);
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, (FONT_FAMILY, 24))
            .margin(14)
            .x_label_area_size(48)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..t_end, y0..y1)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc(panel.y_label.as_str())
            .label_style((FONT_FAMILY, 15))
            .axis_desc_style((FONT_FAMILY, 17))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(|e| e.to_string())?;
        // The end of the trajectory: after t_f the loop only holds the target.
        chart
            .draw_series(DashedLineSeries::new([(t_f, y0), (t_f, y1)], 4, 4, BLACK.mix(0.35).stroke_width(1)))
            .map_err(|e| e.to_string())?
            .label("t_f")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK.mix(0.35)));
        for l in &panel.lines {
            let style = l.color.stroke_width(2);
            let drawn = if l.dashed {
                chart.draw_series(DashedLineSeries::new(l.points.iter().copied(), 9, 6, style))
            } else {
                chart.draw_series(LineSeries::new(l.points.iter().copied(), style))
            }
            .map_err(|e| e.to_string())?;
            if !l.label.is_empty() {
                let color = l.color;
                drawn
                    .label(l.label.as_str())
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2)));
            }
        }
        chart
            .configure_series_labels()
            .label_font((FONT_FAMILY, 14))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|e| e.to_string())?;
    }
    root.present().map_err(|e| e.to_string())
}
