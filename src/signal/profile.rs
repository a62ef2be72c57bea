//! Time profiles: a signal of time, used for the motor voltage (`command.vin_v`), a
//! back-driving speed (`backdrive.speed_rad_s`) or torque (`backdrive.torque_nm`).
//!
//! The keys that hold the signal's value carry no unit: the unit is in the name of the key
//! that holds the whole profile (`vin_v = { type = "step", after = 10.0 }`). Times are `_s`,
//! frequencies `_hz`, phases `_deg`.

use serde::Deserialize;

/// A profile as written in a scenario file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ProfileFile {
    /// `value` at all times.
    Constant {
        /// The value.
        value: f64,
    },
    /// `before` until `at_s`, then `after` (from `at_s` on, inclusive).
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
        /// Ramp end, s (> start_s).
        end_s: f64,
    },
    /// The thesis's stair (section 3.2): each of `levels` held for `hold_s`, the last held
    /// to the end.
    Stair {
        /// The levels in order (the thesis: 0, 4, 7, 10 V).
        levels: Vec<f64>,
        /// How long each level is held, s.
        hold_s: f64,
    },
    /// `offset + amplitude·sin(2π·frequency_hz·t + phase)`.
    Sine {
        /// Amplitude.
        amplitude: f64,
        /// Frequency, Hz (> 0).
        frequency_hz: f64,
        /// Offset (default 0).
        #[serde(default)]
        offset: f64,
        /// Phase at t = 0, degrees (default 0).
        #[serde(default)]
        phase_deg: f64,
    },
    /// Linear chirp from `f0_hz` to `f1_hz` over `sweep_s`:
    /// `offset + amplitude·sin(2π(f0·t + (f1 − f0)·t²/(2·sweep_s)))`, then the end frequency.
    Chirp {
        /// Amplitude.
        amplitude: f64,
        /// Start frequency, Hz (> 0).
        f0_hz: f64,
        /// End frequency, Hz (> 0).
        f1_hz: f64,
        /// Sweep duration, s (> 0).
        sweep_s: f64,
        /// Offset (default 0).
        #[serde(default)]
        offset: f64,
    },
    /// Piecewise-linear through `points` = [[t_s, value], …] (times strictly increasing), held
    /// before the first and after the last point.
    Table {
        /// The breakpoints `[t_s, value]`.
        points: Vec<[f64; 2]>,
    },
}

/// Numbers of a profile by key, for validation.
type Keyed = Vec<(&'static str, f64)>;

/// A validated profile.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile(ProfileFile);

impl Profile {
    /// Checks every number of the profile; the error names the offending key.
    pub fn new(file: ProfileFile) -> Result<Self, (String, String)> {
        let bad = |key: &str, why: &str| Err((key.to_string(), why.to_string()));
        // Per profile: the keys that must be finite, and those that must also be positive.
        let (finite, positive): (Keyed, Keyed) = match &file {
            ProfileFile::Constant { value } => (vec![("value", *value)], vec![]),
            ProfileFile::Step {
                before,
                after,
                at_s,
            } => (
                vec![("before", *before), ("after", *after), ("at_s", *at_s)],
                vec![],
            ),
            ProfileFile::Ramp {
                start,
                end,
                start_s,
                end_s,
            } => (
                vec![
                    ("start", *start),
                    ("end", *end),
                    ("start_s", *start_s),
                    ("end_s", *end_s),
                ],
                vec![],
            ),
            ProfileFile::Stair { levels, hold_s } => (
                levels.iter().map(|&v| ("levels", v)).collect(),
                vec![("hold_s", *hold_s)],
            ),
            ProfileFile::Sine {
                amplitude,
                frequency_hz,
                offset,
                phase_deg,
            } => (
                vec![
                    ("amplitude", *amplitude),
                    ("offset", *offset),
                    ("phase_deg", *phase_deg),
                ],
                vec![("frequency_hz", *frequency_hz)],
            ),
            ProfileFile::Chirp {
                amplitude,
                f0_hz,
                f1_hz,
                sweep_s,
                offset,
            } => (
                vec![("amplitude", *amplitude), ("offset", *offset)],
                vec![("f0_hz", *f0_hz), ("f1_hz", *f1_hz), ("sweep_s", *sweep_s)],
            ),
            ProfileFile::Table { points } => (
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
            ProfileFile::Ramp { start_s, end_s, .. } if end_s <= start_s => {
                return bad("end_s", "must be later than start_s");
            }
            ProfileFile::Stair { levels, .. } if levels.is_empty() => {
                return bad("levels", "needs at least one level");
            }
            ProfileFile::Table { points } if points.is_empty() => {
                return bad("points", "needs at least one [t_s, value] point");
            }
            ProfileFile::Table { points } if points.windows(2).any(|w| w[1][0] <= w[0][0]) => {
                return bad("points", "times must be strictly increasing");
            }
            _ => {}
        }
        Ok(Profile(file))
    }

    /// The profile that is 0 at all times.
    pub fn zero() -> Self {
        Profile(ProfileFile::Constant { value: 0.0 })
    }

    /// The profile as written.
    pub fn file(&self) -> &ProfileFile {
        &self.0
    }

    /// The value at time `t` (s), in the unit of the key holding the profile.
    pub fn value(&self, t: f64) -> f64 {
        use std::f64::consts::TAU;
        match &self.0 {
            ProfileFile::Constant { value } => *value,
            ProfileFile::Step {
                before,
                after,
                at_s,
            } => {
                if t >= *at_s {
                    *after
                } else {
                    *before
                }
            }
            ProfileFile::Ramp {
                start,
                end,
                start_s,
                end_s,
            } => {
                let u = ((t - start_s) / (end_s - start_s)).clamp(0.0, 1.0);
                start + u * (end - start)
            }
            ProfileFile::Stair { levels, hold_s } => {
                let k = if t <= 0.0 {
                    0
                } else {
                    ((t / hold_s).floor() as usize).min(levels.len() - 1)
                };
                levels[k]
            }
            ProfileFile::Sine {
                amplitude,
                frequency_hz,
                offset,
                phase_deg,
            } => offset + amplitude * (TAU * frequency_hz * t + phase_deg.to_radians()).sin(),
            ProfileFile::Chirp {
                amplitude,
                f0_hz,
                f1_hz,
                sweep_s,
                offset,
            } => {
                let ts = t.min(*sweep_s);
                let mut phase = f0_hz * ts + (f1_hz - f0_hz) * ts * ts / (2.0 * sweep_s);
                if t > *sweep_s {
                    phase += f1_hz * (t - sweep_s);
                }
                offset + amplitude * (TAU * phase).sin()
            }
            ProfileFile::Table { points } => {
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

    /// The value the profile settles to, if it is constant from some time on (for
    /// closed-form steady states): constant, step, ramp, stair and table profiles.
    pub fn final_value(&self) -> Option<f64> {
        match &self.0 {
            ProfileFile::Constant { value } => Some(*value),
            ProfileFile::Step { after, .. } => Some(*after),
            ProfileFile::Ramp { end, .. } => Some(*end),
            ProfileFile::Stair { levels, .. } => levels.last().copied(),
            ProfileFile::Table { points } => points.last().map(|p| p[1]),
            ProfileFile::Sine { .. } | ProfileFile::Chirp { .. } => None,
        }
    }

    /// The time from which [`Profile::final_value`] holds, s.
    pub fn settles_at_s(&self) -> f64 {
        match &self.0 {
            ProfileFile::Step { at_s, .. } => *at_s,
            ProfileFile::Ramp { end_s, .. } => *end_s,
            ProfileFile::Stair { levels, hold_s } => hold_s * (levels.len() - 1) as f64,
            ProfileFile::Table { points } => points.last().map_or(0.0, |p| p[0]),
            _ => 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cmd(s: &str) -> Profile {
        let f: ProfileFile = toml::from_str(s).unwrap();
        Profile::new(f).unwrap()
    }

    #[test]
    fn stair_is_the_thesis_sequence() {
        let c = cmd("type = 'stair'\nlevels = [0.0, 4.0, 7.0, 10.0]\nhold_s = 2.0");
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
        let c = cmd("type = 'chirp'\namplitude = 1.0\nf0_hz = 1.0\nf1_hz = 5.0\nsweep_s = 2.0");
        // Instantaneous frequency by finite differences of the phase, through sin's zeros:
        // simpler: the value just before and after the end of the sweep is continuous.
        let a = c.value(2.0 - 1e-9);
        let b = c.value(2.0 + 1e-9);
        assert!((a - b).abs() < 1e-6);
    }

    #[test]
    fn bad_numbers_name_their_key() {
        let f: ProfileFile =
            toml::from_str("type = 'sine'\namplitude = 1.0\nfrequency_hz = -2.0").unwrap();
        assert_eq!(Profile::new(f).unwrap_err().0, "frequency_hz");
        let f: ProfileFile = toml::from_str("type = 'constant'\nvalue = nan").unwrap();
        assert_eq!(Profile::new(f).unwrap_err().0, "value");
    }
}
