//! [`Sim`], a run's mutable state with its stepping method, and the one control period
//! every caller advances it by ([`Sim::period`]): the loop, the impedance measurement, the
//! simulated and replayed drives.

use crate::scenario::Scenario;
use crate::sim::protection::Protection;
use crate::sim::state::{RunError, SimState};
use crate::sim::stepping::Stepper;

/// A run's state and its stepping method: what the loop, the drivers and the impedance
/// measurement advance. Reads and writes of the state go through [`SimState`] (`Deref`).
pub struct Sim {
    /// The multibody, actuators and patient.
    pub state: SimState,
    /// The method's working memory and accuracy report.
    pub stepper: Stepper,
    /// The scenario's faults and the run loop's protective stop.
    pub protection: Protection,
}

impl std::ops::Deref for Sim {
    type Target = SimState;
    fn deref(&self) -> &SimState {
        &self.state
    }
}

impl std::ops::DerefMut for Sim {
    fn deref_mut(&mut self) -> &mut SimState {
        &mut self.state
    }
}

/// Which control period [`Sim::period`] advances, and so the end time of each substep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Period {
    /// Step k (1-based) of the scenario's grid, from (k − 1)·dt to k·dt: the substep ends
    /// are recomputed from the step count so that they do not drift by round-off.
    Step(usize),
    /// From `t0` to `t1` (a replayed log's own sample times), in equal substeps.
    Span(f64, f64),
}

/// Where [`Sim::period`] takes the terminal voltages from.
pub enum PeriodCommand<'a> {
    /// The scenario's own: its `[controller]` (run once at the start of the period, the
    /// voltage held over it) or each joint's command profile.
    Scenario,
    /// A driver's: fills the voltage of every joint (before the supply limit) from the
    /// state at the start of each substep.
    PerSubstep(&'a mut dyn FnMut(&SimState, &mut Vec<f64>)),
}

impl Period {
    fn substep_end(self, scn: &Scenario, s: u32) -> f64 {
        match self {
            Period::Step(k) => {
                let h = scn.dt_s / scn.substeps as f64;
                (k - 1) as f64 * scn.dt_s + (s + 1) as f64 * h
            }
            Period::Span(t0, t1) => t0 + (t1 - t0) * (s + 1) as f64 / scn.substeps as f64,
        }
    }
}

impl Sim {
    /// Advances one control period by the scenario's substeps and stepping method: the one
    /// period every caller uses (the run loop, the impedance measurement, the simulated and
    /// replayed drives). `after(sim, s)` sees the state after substep `s`.
    ///
    /// Under the scenario's own command the protective stop checks the state first (where
    /// a drive reads), then the controller runs; a driver's command is checked by the
    /// driver's own safety layer. In both, the faults due by the end of the period fire
    /// there ([`Protection`]), and the command each substep gets is the faulted one.
    pub fn period(
        &mut self,
        scn: &Scenario,
        period: Period,
        mut command: PeriodCommand,
        after: &mut dyn FnMut(&Sim, u32) -> Result<(), RunError>,
    ) -> Result<(), RunError> {
        if matches!(command, PeriodCommand::Scenario) {
            if !self.protection.is_idle() {
                let step = match period {
                    Period::Step(k) => k - 1,
                    Period::Span(..) => 0,
                };
                self.protection.check(scn, &mut self.state, step);
            }
            self.control(scn);
        }
        let mut vins = Vec::new();
        for s in 0..scn.substeps {
            let t_end = period.substep_end(scn, s);
            let h = t_end - self.t_s;
            match &mut command {
                PeriodCommand::Scenario => self.advance(scn, h)?,
                PeriodCommand::PerSubstep(fill) => {
                    fill(&self.state, &mut vins);
                    for (j, v) in vins.iter_mut().enumerate() {
                        *v = self.state.faults.vin(j, *v);
                    }
                    self.advance_with(scn, h, |j, _| vins[j])?;
                }
            }
            self.t_s = t_end;
            if s + 1 == scn.substeps && !self.protection.is_idle() {
                let step = match period {
                    Period::Step(k) => k,
                    Period::Span(..) => 0,
                };
                self.protection.fire(scn, &mut self.state, step);
            }
            after(self, s)?;
        }
        Ok(())
    }

    /// The initial state of `scn`.
    pub fn new(scn: &Scenario) -> Result<Self, RunError> {
        let mut state = SimState::new(scn)?;
        let stepper = Stepper::new(&state, scn)?;
        let mut protection = Protection::new(scn);
        // Faults at t_s = 0 act from the first period on.
        protection.fire(scn, &mut state, 0);
        Ok(Sim {
            state,
            stepper,
            protection,
        })
    }

    /// Advances `h` under the scenario's command profiles (or the controller's held
    /// voltages) by the scenario's stepping method.
    pub fn advance(&mut self, scn: &Scenario, h: f64) -> Result<(), RunError> {
        // Taken out for the step (the stepper borrows the state), as the held voltages.
        let faults = std::mem::take(&mut self.state.faults);
        let r = if scn.controller.is_some() {
            let held = std::mem::take(&mut self.state.vin_held);
            let r = self.advance_with(scn, h, |j, _| faults.vin(j, held[j]));
            self.state.vin_held = held;
            r
        } else {
            self.advance_with(scn, h, |j, t| faults.vin(j, scn.joints[j].command.value(t)))
        };
        self.state.faults = faults;
        r
    }

    /// Advances `h` with `vin(j, t)` the terminal voltages, by the scenario's stepping
    /// method (see [`crate::sim::stepping`]).
    pub fn advance_with(
        &mut self,
        scn: &Scenario,
        h: f64,
        vin: impl Fn(usize, f64) -> f64,
    ) -> Result<(), RunError> {
        self.stepper.advance(&mut self.state, scn, h, &vin)
    }
}
