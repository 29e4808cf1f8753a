//! The quasi-steady falling-plate model of Andersen, Pesavento & Wang (2005, J. Fluid Mech. 541, "Unsteady
//! aerodynamics of fluttering and tumbling plates", eqs. 2.1-2.6 in their nondimensional form), integrated with
//! classical RK4. Lengths are in chords, times in the model's unit; y is up.

use serde::{Deserialize, Serialize};

/// Translational lift coefficient C_T.
pub const C_T: f64 = 1.2;
/// Rotational lift coefficient C_R.
pub const C_R: f64 = std::f64::consts::PI;
/// Drag coefficients A and B of F = (1/pi)(A - B (u^2 - v^2)/|V|^2) |V| (u, v).
pub const DRAG_A: f64 = 1.4;
/// See [`DRAG_A`].
pub const DRAG_B: f64 = 1.0;
/// Rotational damping tau = (mu1 + mu2 |omega|) omega.
pub const MU1: f64 = 0.2;
/// See [`MU1`].
pub const MU2: f64 = 0.2;

/// The plate's state: body-frame velocity (u along the chord, v normal to it), angle, angular velocity, position.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlateState {
    /// Velocity along the chord.
    pub u: f64,
    /// Velocity normal to the chord.
    pub v: f64,
    /// Angle of the chord from the horizontal, radians.
    pub theta: f64,
    /// Angular velocity theta'.
    pub omega: f64,
    /// Horizontal position.
    pub x: f64,
    /// Vertical position (up).
    pub y: f64,
}

impl PlateState {
    /// A plate released nearly at rest, tilted by `theta`.
    pub fn released(theta: f64) -> Self {
        // A small initial speed keeps |V| away from zero, where the drag and lift terms are undefined.
        Self {
            u: 0.3,
            v: 0.0,
            theta,
            omega: 0.0,
            x: 0.0,
            y: 0.0,
        }
    }

    fn add(&self, d: &PlateState, h: f64) -> PlateState {
        PlateState {
            u: self.u + h * d.u,
            v: self.v + h * d.v,
            theta: self.theta + h * d.theta,
            omega: self.omega + h * d.omega,
            x: self.x + h * d.x,
            y: self.y + h * d.y,
        }
    }
}

/// The model at dimensionless moment of inertia I*.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Plate {
    /// Dimensionless moment of inertia I*: flutter up to about 1.2, tumble at 1.3-1.4, irregular above.
    pub inertia: f64,
}

impl Plate {
    /// Time derivative of the state (APW 2005 eqs. 2.1-2.6).
    pub fn derivative(&self, s: &PlateState) -> PlateState {
        let i = self.inertia;
        let speed = (s.u * s.u + s.v * s.v).sqrt().max(1e-9);
        let gamma = (2.0 / std::f64::consts::PI) * (-C_T * s.u * s.v / speed + C_R * s.omega);
        let drag = (1.0 / std::f64::consts::PI) * (DRAG_A - DRAG_B * (s.u * s.u - s.v * s.v) / (speed * speed)) * speed;
        let (fu, fv) = (drag * s.u, drag * s.v);
        let tau = (MU1 + MU2 * s.omega.abs()) * s.omega;
        let (sin, cos) = s.theta.sin_cos();
        PlateState {
            u: ((i + 1.0) * s.omega * s.v - gamma * s.v - sin - fu) / i,
            v: (-i * s.omega * s.u + gamma * s.u - cos - fv) / (i + 1.0),
            theta: s.omega,
            omega: (-s.u * s.v - tau) / (0.25 * (i + 0.5)),
            x: s.u * cos - s.v * sin,
            y: s.u * sin + s.v * cos,
        }
    }

    /// One classical Runge-Kutta step of size `h`.
    pub fn step(&self, s: &PlateState, h: f64) -> PlateState {
        let k1 = self.derivative(s);
        let k2 = self.derivative(&s.add(&k1, h / 2.0));
        let k3 = self.derivative(&s.add(&k2, h / 2.0));
        let k4 = self.derivative(&s.add(&k3, h));
        PlateState {
            u: s.u + h / 6.0 * (k1.u + 2.0 * k2.u + 2.0 * k3.u + k4.u),
            v: s.v + h / 6.0 * (k1.v + 2.0 * k2.v + 2.0 * k3.v + k4.v),
            theta: s.theta + h / 6.0 * (k1.theta + 2.0 * k2.theta + 2.0 * k3.theta + k4.theta),
            omega: s.omega + h / 6.0 * (k1.omega + 2.0 * k2.omega + 2.0 * k3.omega + k4.omega),
            x: s.x + h / 6.0 * (k1.x + 2.0 * k2.x + 2.0 * k3.x + k4.x),
            y: s.y + h / 6.0 * (k1.y + 2.0 * k2.y + 2.0 * k3.y + k4.y),
        }
    }

    /// The states at t = k h for k = 0..=steps.
    pub fn simulate(&self, start: PlateState, h: f64, steps: usize) -> Vec<PlateState> {
        let mut out = Vec::with_capacity(steps + 1);
        let mut s = start;
        out.push(s);
        for _ in 0..steps {
            s = self.step(&s, h);
            out.push(s);
        }
        out
    }
}

/// Times at which omega changes sign.
pub fn omega_reversals(states: &[PlateState], h: f64) -> Vec<f64> {
    states
        .windows(2)
        .enumerate()
        .filter(|(_, w)| (w[0].omega < 0.0) != (w[1].omega < 0.0))
        .map(|(k, w)| {
            // Linear interpolation of the crossing inside the step.
            let f = w[0].omega / (w[0].omega - w[1].omega);
            (k as f64 + f) * h
        })
        .collect()
}
