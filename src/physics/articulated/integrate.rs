//! Classical RK4 on (q, q̇) with the ABA, for the arm alone under constant generalised
//! forces, and the same step with an embedded third-order error estimate.
//!
//! Why this estimate: the propagated solution stays classical RK4 (the accuracy the
//! engine is checked to), and the estimate costs one evaluation more (5 instead of 4,
//! +25 %; and the fifth, f at the new state, is the next step's first when the forces do
//! not change), where step doubling costs 11 (+175 %) and a 5(4) pair (Dormand–Prince)
//! replaces the method. Classical RK4's four stages admit no embedded third-order formula
//! of their own (the order conditions force RK4's weights), so the fifth stage
//! `k5 = f(t + h, y⁺)` is added; the weights `(1/6, 1/3, 1/3, 1/6 − σ, σ)` are third order
//! for every σ, and `RK4 − RK3 = σ·h·(k4 − k5)`. With σ = 1/6 the estimate is
//! `h/6·|k5 − k4|`: the local error of the third-order companion, O(h⁴), an upper bound in
//! practice for RK4's own O(h⁵) local error.

use super::{ArticulatedData, ArticulatedModel};

/// The embedded error estimate of one RK4 step: max over the DoFs of |RK4 − RK3|.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepError {
    /// Position estimate, rad or m.
    pub q: f64,
    /// Velocity estimate, rad/s or m/s.
    pub qd: f64,
}

impl ArticulatedModel {
    /// One classical RK4 step of `h` seconds on (q, q̇) under constant generalised forces
    /// `tau` (N·m or N) and the model's damping, in place. Four ABA evaluations; no
    /// allocation.
    pub fn rk4_step(
        &self,
        data: &mut ArticulatedData,
        q: &mut [f64],
        qd: &mut [f64],
        tau: &[f64],
        h: f64,
    ) {
        self.rk4(data, q, qd, tau, h, false);
    }

    /// [`Self::rk4_step`] with the embedded third-order error estimate (one more ABA
    /// evaluation, at the new state).
    pub fn rk4_step_with_error(
        &self,
        data: &mut ArticulatedData,
        q: &mut [f64],
        qd: &mut [f64],
        tau: &[f64],
        h: f64,
    ) -> StepError {
        self.rk4(data, q, qd, tau, h, true)
    }

    fn rk4(
        &self,
        data: &mut ArticulatedData,
        q: &mut [f64],
        qd: &mut [f64],
        tau: &[f64],
        h: f64,
        estimate: bool,
    ) -> StepError {
        let n = self.bodies.len();
        assert!(q.len() == n && qd.len() == n, "one q and q̇ per DoF");
        // The stage buffers leave `data` while `forward` borrows it; `take` swaps in empty
        // vectors, which do not allocate.
        let mut k = std::mem::take(&mut data.rk_a);
        let mut sq = std::mem::take(&mut data.rk_q);
        let mut sv = std::mem::take(&mut data.rk_v);
        let [a1, a2, a3, a4, a5] = &mut k;
        self.forward(data, q, qd, tau, &[], a1);
        // Stage i+1 at (q + c·h·vᵢ, q̇ + c·h·aᵢ), with vᵢ = q̇ + cᵢ·h·aᵢ₋₁ written out.
        for i in 0..n {
            sq[i] = q[i] + 0.5 * h * qd[i];
            sv[i] = qd[i] + 0.5 * h * a1[i];
        }
        self.forward(data, &sq, &sv, tau, &[], a2);
        for i in 0..n {
            sq[i] = q[i] + 0.5 * h * (qd[i] + 0.5 * h * a1[i]);
            sv[i] = qd[i] + 0.5 * h * a2[i];
        }
        self.forward(data, &sq, &sv, tau, &[], a3);
        for i in 0..n {
            sq[i] = q[i] + h * (qd[i] + 0.5 * h * a2[i]);
            sv[i] = qd[i] + h * a3[i];
        }
        self.forward(data, &sq, &sv, tau, &[], a4);
        // q⁺ = q + h/6·(v1 + 2·v2 + 2·v3 + v4) = q + h·q̇ + h²/6·(a1 + a2 + a3).
        for i in 0..n {
            q[i] += h * qd[i] + h * h / 6.0 * (a1[i] + a2[i] + a3[i]);
            qd[i] += h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
        }
        let mut err = StepError::default();
        if estimate {
            self.forward(data, q, qd, tau, &[], a5);
            for i in 0..n {
                // k4's velocity is sv (q̇ + h·a3), k5's is the new q̇.
                err.q = err.q.max((h / 6.0 * (qd[i] - sv[i])).abs());
                err.qd = err.qd.max((h / 6.0 * (a5[i] - a4[i])).abs());
            }
        }
        data.rk_a = k;
        data.rk_q = sq;
        data.rk_v = sv;
        err
    }
}
