//! `svasim impedance`: the measurement of [`crate::analysis::impedance`] over frequencies or speeds,
//! for several actuators, beside the closed form; CSV, Bode plot and table.

use super::common;
use crate::actuator::ActuatorKind;
use crate::analysis::impedance::{self, ImpedanceError, ImpedanceSetup};
use crate::format::plot::{Curve as PlotCurve, Figure, Panel, Style};
use crate::format::record;
use crate::report::schema::{ImpedancePointJson, ImpedanceReport, SCHEMA_VERSION};
use crate::scenario::Scenario;
use anyhow::{bail, Result};
use nalgebra::Complex;
use std::f64::consts::TAU;
use std::path::PathBuf;
use std::process::ExitCode;

/// Most `--points`: each point is a whole run per actuator.
pub const MAX_POINTS: usize = 1000;

/// A `--points` count, bounded by [`MAX_POINTS`] (at least 2 is checked with the mode).
fn points_count(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if n <= MAX_POINTS => Ok(n),
        _ => Err(format!(
            "'{s}' is not a whole number of points up to {MAX_POINTS}"
        )),
    }
}

/// The command line of `svasim impedance`.
#[derive(Debug, Clone, clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// The scenario file (TOML).
    pub scenario: PathBuf,
    /// The joint to back-drive.
    #[arg(long)]
    pub joint: String,
    /// `frequency` (sinusoids from fmin to fmax) or `speed` (constant speeds).
    #[arg(long, value_enum, default_value_t = Mode::Frequency)]
    pub mode: Mode,
    /// Lowest frequency, Hz (frequency mode) or speed, rad/s (speed mode).
    #[arg(long, default_value_t = 0.1)]
    pub fmin: f64,
    /// Highest frequency, Hz (frequency mode) or speed, rad/s (speed mode).
    #[arg(long, default_value_t = 50.0)]
    pub fmax: f64,
    /// Number of frequencies (log-spaced) or speeds (evenly spaced).
    #[arg(long, default_value_t = 15, value_parser = points_count)]
    pub points: usize,
    /// Back-driving speed amplitude, rad/s (frequency mode).
    #[arg(long, default_value_t = 1.0)]
    pub amplitude: f64,
    /// Comma-separated actuator kinds: sva, stiff, sea, ideal, none.
    #[arg(
        long,
        value_delimiter = ',',
        value_parser = super::common::actuator_kind,
        default_value = "sva,stiff,sea"
    )]
    pub actuators: Vec<ActuatorKind>,
    /// Run the scenario's own command instead of shorting the motor.
    #[arg(long)]
    pub under_command: bool,
    /// Output folder.
    #[arg(long, default_value = "runs")]
    pub out: PathBuf,
}

/// What `svasim impedance` sweeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Mode {
    /// Sinusoids from fmin to fmax, Hz (log-spaced).
    Frequency,
    /// Constant back-driving speeds from fmin to fmax, rad/s (evenly spaced).
    Speed,
}

/// One actuator's measured and closed-form impedance at each point.
#[derive(Debug, Clone)]
pub struct Curve {
    /// The actuator.
    pub kind: ActuatorKind,
    /// Measured Z per point.
    pub measured: Vec<Complex<f64>>,
    /// Closed-form Z per point (shorted, lossless, frictionless).
    pub analytic: Vec<Complex<f64>>,
    /// The closed form on a dense grid over the same range, for the plot.
    pub analytic_dense: Vec<(f64, Complex<f64>)>,
}

fn invalid(e: impl std::fmt::Display) -> anyhow::Error {
    anyhow::anyhow!("{e}")
}

/// Checks the request against the scenario before anything runs.
pub fn setup(req: &Args, scn: &Scenario) -> Result<(ImpedanceSetup, Vec<f64>)> {
    let Some(joint) = scn.joints.iter().position(|j| j.name == req.joint) else {
        let names: Vec<&str> = scn.joints.iter().map(|j| j.name.as_str()).collect();
        bail!(
            "--joint: no moving joint '{}' in {} (moving joints: {})",
            req.joint,
            scn.robot.source.display(),
            names.join(", ")
        );
    };
    super::common::distinct_kinds(&req.actuators)?;
    let actuators = req.actuators.clone();
    for &k in &actuators {
        scn.joints[joint].spec.model(k).map_err(|e| {
            invalid(format!(
                "--actuators {}: joints.{}.actuator: {e}",
                k.name(),
                req.joint
            ))
        })?;
    }
    if !(req.amplitude.is_finite() && req.amplitude > 0.0) {
        bail!("--amplitude: {} rad/s must be positive", req.amplitude);
    }
    let points = match req.mode {
        Mode::Frequency => {
            impedance::frequencies(req.fmin, req.fmax, req.points, scn.dt_s).map_err(invalid)?
        }
        Mode::Speed => {
            if !(req.fmin.is_finite() && req.fmin > 0.0 && req.fmax > req.fmin) {
                bail!(
                    "--fmin/--fmax: speeds must satisfy 0 < fmin < fmax (rad/s), got {} and {}",
                    req.fmin,
                    req.fmax
                );
            }
            if req.points < 2 {
                bail!("--points: at least 2");
            }
            (0..req.points)
                .map(|k| req.fmin + (req.fmax - req.fmin) * k as f64 / (req.points - 1) as f64)
                .collect()
        }
    };
    Ok((
        ImpedanceSetup {
            joint,
            actuators,
            amplitude_rad_s: req.amplitude,
            shorted: !req.under_command,
        },
        points,
    ))
}

/// Measures every curve (frequencies in parallel), reporting `(points done, total)` over
/// all actuators to `on_done`.
pub fn measure(
    scn: &Scenario,
    setup: &ImpedanceSetup,
    points: &[f64],
    speed_mode: bool,
    on_done: crate::util::jobs::OnDone,
) -> Result<Vec<Curve>, ImpedanceError> {
    use rayon::prelude::*;
    let js = &scn.joints[setup.joint];
    let done = std::sync::atomic::AtomicUsize::new(0);
    let total = setup.actuators.len() * points.len();
    setup
        .actuators
        .iter()
        .map(|&kind| {
            let model = js.spec.model(kind).map_err(ImpedanceError::Invalid)?;
            let measured = points
                .par_iter()
                .map(|&p| {
                    let z = if speed_mode {
                        impedance::measure_speed(scn, setup, kind, p).map(|z| Complex::new(z, 0.0))
                    } else {
                        impedance::measure_frequency(scn, setup, kind, p)
                    };
                    on_done(
                        done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1,
                        total,
                    );
                    z
                })
                .collect::<Vec<_>>()
                .into_iter()
                .collect::<Result<Vec<_>, _>>()?;
            let closed = |p: f64| {
                let s = if speed_mode {
                    Complex::new(0.0, 0.0)
                } else {
                    Complex::new(0.0, TAU * p)
                };
                model.impedance_shorted(s)
            };
            let analytic = points.iter().map(|&p| closed(p)).collect();
            let (lo, hi) = (points[0], points[points.len() - 1]);
            let analytic_dense = (0..=200)
                .map(|k| {
                    let u = k as f64 / 200.0;
                    let p = if speed_mode {
                        lo + u * (hi - lo)
                    } else {
                        lo * (hi / lo).powf(u)
                    };
                    (p, closed(p))
                })
                .collect();
            Ok(Curve {
                kind,
                measured,
                analytic,
                analytic_dense,
            })
        })
        .collect()
}

fn phase_deg(z: Complex<f64>) -> f64 {
    z.arg().to_degrees()
}

/// The CSV table: `f_Hz` (or `speed_rad_s`), then per actuator measured and closed-form
/// magnitude and phase.
pub fn csv(points: &[f64], curves: &[Curve], speed_mode: bool) -> record::CsvTable {
    let mut header = vec![if speed_mode { "speed_rad_s" } else { "f_Hz" }.to_string()];
    for c in curves {
        let a = c.kind.name();
        for q in [
            "mag_measured_nms_per_rad",
            "phase_measured_deg",
            "mag_analytic_nms_per_rad",
            "phase_analytic_deg",
        ] {
            header.push(format!("{a}.{q}"));
        }
    }
    let mut table = record::CsvTable::new(header);
    for (k, &p) in points.iter().enumerate() {
        let mut row = vec![p.into()];
        for c in curves {
            let (m, a) = (c.measured[k], c.analytic[k]);
            row.extend([m.norm(), phase_deg(m), a.norm(), phase_deg(a)].map(Into::into));
        }
        table.push(row);
    }
    table
}

/// A recorded quantity of a curve: its name, how to take it from Z, and which Z.
type Quantity<'a> = (&'static str, fn(Complex<f64>) -> f64, &'a [Complex<f64>]);

/// The curves for the recording, one row per point on the `point` timeline:
/// `impedance/f_hz` (or `impedance/speed_rad_s`), then per actuator
/// `impedance/<actuator>/{mag,phase}_{measured,analytic}…` in the CSV's units.
pub fn series(
    points: &[f64],
    curves: &[Curve],
    speed_mode: bool,
) -> crate::format::record::SeriesLog {
    use crate::format::record::Series;
    let x = if speed_mode { "speed_rad_s" } else { "f_hz" };
    let mut series = vec![Series {
        entity_path: format!("impedance/{x}"),
        csv_column: x.into(),
        values: points.to_vec(),
    }];
    for c in curves {
        let a = c.kind.name();
        let quantities: [Quantity; 4] = [
            ("mag_measured_nms_per_rad", |z| z.norm(), &c.measured),
            ("phase_measured_deg", phase_deg, &c.measured),
            ("mag_analytic_nms_per_rad", |z| z.norm(), &c.analytic),
            ("phase_analytic_deg", phase_deg, &c.analytic),
        ];
        for (name, f, zs) in quantities {
            series.push(Series {
                entity_path: format!("impedance/{a}/{name}"),
                csv_column: format!("{a}.{name}"),
                values: zs.iter().map(|&z| f(z)).collect(),
            });
        }
    }
    crate::format::record::SeriesLog {
        times_s: (0..points.len()).map(|k| k as f64).collect(),
        series,
        events: Vec::new(),
    }
}

/// The Bode plot (frequency mode) or impedance-against-speed plot.
pub fn figure(points: &[f64], curves: &[Curve], speed_mode: bool, title: &str) -> Figure {
    let x_label = if speed_mode {
        "back-driving speed [rad/s]"
    } else {
        "frequency [Hz]"
    };
    let mut mag = Panel {
        title: format!("{title}: |Z| at the joint"),
        x_label: x_label.into(),
        y_label: "|Z| [N·m·s/rad]".into(),
        log_x: !speed_mode,
        log_y: true,
        series: vec![],
    };
    let mut ph = Panel {
        title: "phase of Z".into(),
        x_label: x_label.into(),
        y_label: "phase [deg]".into(),
        log_x: !speed_mode,
        log_y: false,
        series: vec![],
    };
    for (i, c) in curves.iter().enumerate() {
        let pts = |f: &dyn Fn(Complex<f64>) -> f64, v: &[Complex<f64>]| {
            points
                .iter()
                .zip(v)
                .map(|(&x, &z)| (x, f(z)))
                .collect::<Vec<_>>()
        };
        let dense = |f: &dyn Fn(Complex<f64>) -> f64| {
            c.analytic_dense
                .iter()
                .map(|&(x, z)| (x, f(z)))
                .collect::<Vec<_>>()
        };
        mag.series.push(PlotCurve {
            name: format!("{} closed form", c.kind.name()),
            points: dense(&|z| z.norm()),
            style: Style::Dashed,
            color: i,
        });
        mag.series.push(PlotCurve {
            name: format!("{} simulated", c.kind.name()),
            points: pts(&|z| z.norm(), &c.measured),
            style: Style::Markers,
            color: i,
        });
        ph.series.push(PlotCurve {
            name: format!("{} closed form", c.kind.name()),
            points: dense(&|z| phase_deg(z)),
            style: Style::Dashed,
            color: i,
        });
        ph.series.push(PlotCurve {
            name: format!("{} simulated", c.kind.name()),
            points: pts(&|z| phase_deg(z), &c.measured),
            style: Style::Markers,
            color: i,
        });
    }
    let panels = if speed_mode { vec![mag] } else { vec![mag, ph] };
    Figure {
        width_px: 900,
        panel_height_px: 420,
        panels,
    }
}

/// Runs the command.
pub fn exec(req: &Args, progress: super::progress::Progress) -> Result<ExitCode> {
    let scn = common::load_scenario(&req.scenario)?;
    // The options are checked against this scenario: its file leads the error line.
    let (setup, points) =
        setup(req, &scn).map_err(|e| e.context(scn.source.display().to_string()))?;
    let speed_mode = req.mode == Mode::Speed;
    crate::cmd::common::prepare_out_dir(&req.out)?;
    let bar = progress.items("impedance", setup.actuators.len() * points.len(), "points");
    let curves = measure(&scn, &setup, &points, speed_mode, &|d, n| bar.done(d, n))?;
    drop(bar);
    let stem = if speed_mode {
        "impedance_speed"
    } else {
        "impedance"
    };
    let csv_path = req.out.join(format!("{}.{stem}.csv", scn.name));
    record::write_table(&csv_path, &csv(&points, &curves, speed_mode))?;
    let fig = figure(
        &points,
        &curves,
        speed_mode,
        &format!("{} joint {}", scn.name, req.joint),
    );
    let png = req.out.join(format!("{}.{stem}.png", scn.name));
    let svg = req.out.join(format!("{}.{stem}.svg", scn.name));
    fig.write_png(&png)?;
    fig.write_svg(&svg)?;
    let rrd = req.out.join(format!("{}.{stem}.rrd", scn.name));
    record::write_rrd_indexed(
        &rrd,
        "svasim",
        &series(&points, &curves, speed_mode),
        "point",
    )?;
    let json = req.out.join(format!("{}.{stem}.json", scn.name));
    record::write_json(&json, &report(req, &scn, &setup, &points, &curves))?;
    print!("{}", table(&points, &curves, speed_mode));
    println!(
        "wrote {}\nwrote {}\nwrote {}\nwrote {}\nwrote {}",
        csv_path.display(),
        png.display(),
        svg.display(),
        rrd.display(),
        json.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// The measurement as its JSON schema type.
pub fn report(
    req: &Args,
    scn: &Scenario,
    setup: &ImpedanceSetup,
    points: &[f64],
    curves: &[Curve],
) -> ImpedanceReport {
    ImpedanceReport {
        schema_version: SCHEMA_VERSION,
        scenario: scn.name.clone(),
        scenario_file: scn.source.display().to_string(),
        joint: req.joint.clone(),
        mode: match req.mode {
            Mode::Frequency => "frequency",
            Mode::Speed => "speed",
        }
        .into(),
        shorted: setup.shorted,
        amplitude_rad_s: setup.amplitude_rad_s,
        points: points.to_vec(),
        curves: curves
            .iter()
            .map(|c| {
                let pts = c
                    .measured
                    .iter()
                    .zip(&c.analytic)
                    .map(|(&m, &a)| ImpedancePointJson::new(m, a))
                    .collect();
                (c.kind.name().to_string(), pts)
            })
            .collect(),
        complete: true,
    }
}

/// The printed table: per point and actuator, measured and closed-form |Z| and phase.
pub fn table(points: &[f64], curves: &[Curve], speed_mode: bool) -> String {
    let mut s = format!("{:>12}", if speed_mode { "rad/s" } else { "Hz" });
    for c in curves {
        s.push_str(&format!(
            " | {:>5} |Z| sim    closed  phase sim closed",
            c.kind.name()
        ));
    }
    s.push('\n');
    for (k, p) in points.iter().enumerate() {
        s.push_str(&format!("{p:>12.4}"));
        for c in curves {
            let (m, a) = (c.measured[k], c.analytic[k]);
            s.push_str(&format!(
                " | {:>11.4e} {:>10.4e} {:>7.2} {:>7.2}",
                m.norm(),
                a.norm(),
                phase_deg(m),
                phase_deg(a)
            ));
        }
        s.push('\n');
    }
    s
}
