//! Command profiles: the motor terminal voltage Vin(t) of a joint.

use serde::Deserialize;

/// A voltage profile as written in a scenario file (`[joints.NAME.command]`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum CommandFile {
    /// `value_v` at all times.
    Constant {
        /// Voltage, V.
        value_v: f64,
    },
    /// `before_v` until `at_s`, then `after_v` (from `at_s` on, inclusive).
    Step {
        /// Voltage before the step, V (default 0).
        #[serde(default)]
        before_v: f64,
        /// Voltage from the step on, V.
        after_v: f64,
        /// Time of the step, s (default 0).
        #[serde(default)]
        at_s: f64,
    },
    /// Linear from `start_v` at `start_s` to `end_v` at `end_s`, held outside.
    Ramp {
        /// Voltage at and before `start_s`, V.
        start_v: f64,
        /// Voltage at and after `end_s`, V.
        end_v: f64,
        /// Ramp start, s.
        start_s: f64,
        /// Ramp end, s (> start_s).
        end_s: f64,
    },
    /// The thesis's stair (section 3.2): each of `levels_v` held for `hold_s`, the last held
    /// to the end.
    Stair {
        /// The levels in order, V (the thesis: 0, 4, 7, 10).
        levels_v: Vec<f64>,
        /// How long each level is held, s.
        hold_s: f64,
    },
    /// `offset_v + amplitude_v·sin(2π·frequency_hz·t + phase)`.
    Sine {
        /// Amplitude, V.
        amplitude_v: f64,
        /// Frequency, Hz (> 0).
        frequency_hz: f64,
        /// Offset, V (default 0).
        #[serde(default)]
        offset_v: f64,
        /// Phase at t = 0, degrees (default 0).
        #[serde(default)]
        phase_deg: f64,
    },
    /// Linear chirp from `f0_hz` to `f1_hz` over `sweep_s`:
    /// `offset_v + amplitude_v·sin(2π(f0·t + (f1 − f0)·t²/(2·sweep_s)))`, then the end frequency.
    Chirp {
        /// Amplitude, V.
        amplitude_v: f64,
        /// Start frequency, Hz (> 0).
        f0_hz: f64,
        /// End frequency, Hz (> 0).
        f1_hz: f64,
        /// Sweep duration, s (> 0).
        sweep_s: f64,
        /// Offset, V (default 0).
        #[serde(default)]
        offset_v: f64,
    },
    /// Piecewise-linear through `points` = [[t_s, v], …] (times strictly increasing), held
    /// before the first and after the last point.
    Table {
        /// The breakpoints `[t_s, vin_v]`.
        points: Vec<[f64; 2]>,
    },
}

/// A controller target profile (`[joints.NAME.controller.target_nm]` or `…target_rad`):
/// the same shapes as [`CommandFile`], with unit-free value keys because the unit is in
/// the table's own name (N·m for a torque target, rad for a position target).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum TargetFile {
    /// `value` at all times.
    Constant {
        /// The value.
        value: f64,
    },
    /// `before` until `at_s`, then `after`.
    Step {
        /// Value before the step (default 0).
        #[serde(default)]
        before: f64,
        /// Value from the step on.
        after: f64,
        /// Time of the step, s (default 0).
        #[serde(default)]
        at_s: f64,
    },
    /// Linear from `start` at `start_s` to `end` at `end_s`, held outside.
    Ramp {
        /// Value at and before `start_s`.
        start: f64,
        /// Value at and after `end_s`.
        end: f64,
        /// Ramp start, s.
        start_s: f64,
        /// Ramp end, s.
        end_s: f64,
    },
    /// Each of `levels` held for `hold_s`, the last to the end.
    Stair {
        /// The levels in order.
        levels: Vec<f64>,
        /// How long each is held, s.
        hold_s: f64,
    },
    /// `offset + amplitude·sin(2π·frequency_hz·t + phase)`.
    Sine {
        /// Amplitude.
        amplitude: f64,
        /// Frequency, Hz.
        frequency_hz: f64,
        /// Offset (default 0).
        #[serde(default)]
        offset: f64,
        /// Phase at t = 0, degrees (default 0).
        #[serde(default)]
        phase_deg: f64,
    },
    /// Piecewise linear through `points` = [[t_s, value], …].
    Table {
        /// The breakpoints.
        points: Vec<[f64; 2]>,
    },
}

impl TargetFile {
    /// The validated profile; an error names the key as written in the target table.
    pub fn resolve(self) -> Result<Command, (String, String)> {
        let file = match self {
            TargetFile::Constant { value } => CommandFile::Constant { value_v: value },
            TargetFile::Step {
                before,
                after,
                at_s,
            } => CommandFile::Step {
                before_v: before,
                after_v: after,
                at_s,
            },
            TargetFile::Ramp {
                start,
                end,
                start_s,
                end_s,
            } => CommandFile::Ramp {
                start_v: start,
                end_v: end,
                start_s,
                end_s,
            },
            TargetFile::Stair { levels, hold_s } => CommandFile::Stair {
                levels_v: levels,
                hold_s,
            },
            TargetFile::Sine {
                amplitude,
                frequency_hz,
                offset,
                phase_deg,
            } => CommandFile::Sine {
                amplitude_v: amplitude,
                frequency_hz,
                offset_v: offset,
                phase_deg,
            },
            TargetFile::Table { points } => CommandFile::Table { points },
        };
        // The profile's keys end in `_v`; the target's are the same names without it.
        Command::new(file).map_err(|(key, why)| {
            let key = key.strip_suffix("_v").map(str::to_string).unwrap_or(key);
            (key, why)
        })
    }
}

/// Numbers of a profile by key, for validation.
type Keyed = Vec<(&'static str, f64)>;

/// A validated voltage profile.
#[derive(Debug, Clone, PartialEq)]
pub struct Command(CommandFile);

impl Command {
    /// Checks every number of the profile; the error names the offending key.
    pub fn new(file: CommandFile) -> Result<Self, (String, String)> {
        let bad = |key: &str, why: &str| Err((key.to_string(), why.to_string()));
        // Per profile: the keys that must be finite, and those that must also be positive.
        let (finite, positive): (Keyed, Keyed) = match &file {
            CommandFile::Constant { value_v } => (vec![("value_v", *value_v)], vec![]),
            CommandFile::Step {
                before_v,
                after_v,
                at_s,
            } => (
                vec![
                    ("before_v", *before_v),
                    ("after_v", *after_v),
                    ("at_s", *at_s),
                ],
                vec![],
            ),
            CommandFile::Ramp {
                start_v,
                end_v,
                start_s,
                end_s,
            } => (
                vec![
                    ("start_v", *start_v),
                    ("end_v", *end_v),
                    ("start_s", *start_s),
                    ("end_s", *end_s),
                ],
                vec![],
            ),
            CommandFile::Stair { levels_v, hold_s } => (
                levels_v.iter().map(|&v| ("levels_v", v)).collect(),
                vec![("hold_s", *hold_s)],
            ),
            CommandFile::Sine {
                amplitude_v,
                frequency_hz,
                offset_v,
                phase_deg,
            } => (
                vec![
                    ("amplitude_v", *amplitude_v),
                    ("offset_v", *offset_v),
                    ("phase_deg", *phase_deg),
                ],
                vec![("frequency_hz", *frequency_hz)],
            ),
            CommandFile::Chirp {
                amplitude_v,
                f0_hz,
                f1_hz,
                sweep_s,
                offset_v,
            } => (
                vec![("amplitude_v", *amplitude_v), ("offset_v", *offset_v)],
                vec![("f0_hz", *f0_hz), ("f1_hz", *f1_hz), ("sweep_s", *sweep_s)],
            ),
            CommandFile::Table { points } => (
                points
                    .iter()
                    .flat_map(|p| [("points", p[0]), ("points", p[1])])
                    .collect(),
                vec![],
            ),
        };
        for (key, v) in finite {
            if !v.is_finite() {
                return Err((key.to_string(), format!("must be a finite number, got {v}")));
            }
        }
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err((key.to_string(), format!("must be positive, got {v}")));
            }
        }
        match &file {
            CommandFile::Ramp { start_s, end_s, .. } if end_s <= start_s => {
                return bad("end_s", "must be later than start_s");
            }
            CommandFile::Stair { levels_v, .. } if levels_v.is_empty() => {
                return bad("levels_v", "needs at least one level");
            }
            CommandFile::Table { points } if points.is_empty() => {
                return bad("points", "needs at least one [t_s, vin_v] point");
            }
            CommandFile::Table { points } if points.windows(2).any(|w| w[1][0] <= w[0][0]) => {
                return bad("points", "times must be strictly increasing");
            }
            _ => {}
        }
        Ok(Command(file))
    }

    /// The profile as written.
    pub fn file(&self) -> &CommandFile {
        &self.0
    }

    /// Vin at time `t_s`, V (before any supply limit).
    pub fn value(&self, t: f64) -> f64 {
        use std::f64::consts::TAU;
        match &self.0 {
            CommandFile::Constant { value_v } => *value_v,
            CommandFile::Step {
                before_v,
                after_v,
                at_s,
            } => {
                if t >= *at_s {
                    *after_v
                } else {
                    *before_v
                }
            }
            CommandFile::Ramp {
                start_v,
                end_v,
                start_s,
                end_s,
            } => {
                let u = ((t - start_s) / (end_s - start_s)).clamp(0.0, 1.0);
                start_v + u * (end_v - start_v)
            }
            CommandFile::Stair { levels_v, hold_s } => {
                let k = if t <= 0.0 {
                    0
                } else {
                    ((t / hold_s).floor() as usize).min(levels_v.len() - 1)
                };
                levels_v[k]
            }
            CommandFile::Sine {
                amplitude_v,
                frequency_hz,
                offset_v,
                phase_deg,
            } => offset_v + amplitude_v * (TAU * frequency_hz * t + phase_deg.to_radians()).sin(),
            CommandFile::Chirp {
                amplitude_v,
                f0_hz,
                f1_hz,
                sweep_s,
                offset_v,
            } => {
                let ts = t.min(*sweep_s);
                let mut phase = f0_hz * ts + (f1_hz - f0_hz) * ts * ts / (2.0 * sweep_s);
                if t > *sweep_s {
                    phase += f1_hz * (t - sweep_s);
                }
                offset_v + amplitude_v * (TAU * phase).sin()
            }
            CommandFile::Table { points } => {
                if t <= points[0][0] {
                    return points[0][1];
                }
                for w in points.windows(2) {
                    if t <= w[1][0] {
                        let u = (t - w[0][0]) / (w[1][0] - w[0][0]);
                        return w[0][1] + u * (w[1][1] - w[0][1]);
                    }
                }
                points[points.len() - 1][1]
            }
        }
    }

    /// The value the profile settles to, if it is constant from some time on (for the
    /// analytic steady state): constant, step, ramp, stair and table profiles.
    pub fn final_value(&self) -> Option<f64> {
        match &self.0 {
            CommandFile::Constant { value_v } => Some(*value_v),
            CommandFile::Step { after_v, .. } => Some(*after_v),
            CommandFile::Ramp { end_v, .. } => Some(*end_v),
            CommandFile::Stair { levels_v, .. } => levels_v.last().copied(),
            CommandFile::Table { points } => points.last().map(|p| p[1]),
            CommandFile::Sine { .. } | CommandFile::Chirp { .. } => None,
        }
    }

    /// The time from which [`Command::final_value`] holds, s.
    pub fn settles_at_s(&self) -> f64 {
        match &self.0 {
            CommandFile::Step { at_s, .. } => *at_s,
            CommandFile::Ramp { end_s, .. } => *end_s,
            CommandFile::Stair { levels_v, hold_s } => hold_s * (levels_v.len() - 1) as f64,
            CommandFile::Table { points } => points.last().map_or(0.0, |p| p[0]),
            _ => 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cmd(s: &str) -> Command {
        let f: CommandFile = toml::from_str(s).unwrap();
        Command::new(f).unwrap()
    }

    #[test]
    fn stair_is_the_thesis_sequence() {
        let c = cmd("type = 'stair'\nlevels_v = [0.0, 4.0, 7.0, 10.0]\nhold_s = 2.0");
        let v: Vec<f64> = [0.0, 1.9, 2.0, 3.0, 4.5, 6.0, 100.0]
            .iter()
            .map(|&t| c.value(t))
            .collect();
        assert_eq!(v, vec![0.0, 0.0, 4.0, 4.0, 7.0, 10.0, 10.0]);
    }

    #[test]
    fn table_interpolates_and_holds() {
        let c = cmd("type = 'table'\npoints = [[1.0, 0.0], [2.0, 10.0], [4.0, 0.0]]");
        assert_eq!(c.value(0.0), 0.0);
        assert!((c.value(1.5) - 5.0).abs() < 1e-12);
        assert!((c.value(3.0) - 5.0).abs() < 1e-12);
        assert_eq!(c.value(9.0), 0.0);
    }

    #[test]
    fn chirp_frequency_is_continuous_after_the_sweep() {
        let c = cmd("type = 'chirp'\namplitude_v = 1.0\nf0_hz = 1.0\nf1_hz = 5.0\nsweep_s = 2.0");
        // Instantaneous frequency by finite differences of the phase, through sin's zeros:
        // simpler: the value just before and after the end of the sweep is continuous.
        let a = c.value(2.0 - 1e-9);
        let b = c.value(2.0 + 1e-9);
        assert!((a - b).abs() < 1e-6);
    }

    #[test]
    fn bad_numbers_name_their_key() {
        let f: CommandFile =
            toml::from_str("type = 'sine'\namplitude_v = 1.0\nfrequency_hz = -2.0").unwrap();
        assert_eq!(Command::new(f).unwrap_err().0, "frequency_hz");
        let f: CommandFile = toml::from_str("type = 'constant'\nvalue_v = nan").unwrap();
        assert_eq!(Command::new(f).unwrap_err().0, "value_v");
    }
}
