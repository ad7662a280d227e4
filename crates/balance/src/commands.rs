//! Command signals for the balance controller: holds, steps, ramps, sines, smooth polynomial
//! segments and time-ordered sequences of them, each with its derivatives up to the third.
//!
//! The controller needs more than the commanded position: eq. 31 uses the commanded velocity
//! (`L_c = y_c-dot / Y1`), eq. 32 the acceleration (`L_c-dot = y_c-ddot / Y1 - Y1-dot L_c / Y1`)
//! and section 5 the jerk (`L_c-ddot = y_c-triple-dot / Y1`). Every shape here therefore returns
//! a [`CommandSample`] `(pos, vel, acc, jerk)` from closed forms.
//!
//! A [`Command`] is an initial value and a list of [`Segment`]s ordered by start time:
//!
//! 1. find the last segment whose start is at or before `t` (binary search);
//! 2. if `t` lies before that segment's end, evaluate its shape at `t - start`;
//! 3. otherwise hold the segment's end value (velocity, acceleration and jerk zero);
//!    before the first segment hold the initial value.
//!
//! Steps are discontinuities: their impulses in velocity and higher derivatives are not
//! represented (the derivatives are zero on both sides), which is what a controller sampling the
//! command sees. A ramp has a velocity step at each end, a quintic (minimum-jerk) segment an
//! acceleration-continuous start and end with a jerk step, a septic segment a continuous jerk.
//! Cost: O(log k) per evaluation for k segments; no allocation.

use crate::error::{Error, Result};
use planar_multibody::Real;
use std::f64::consts::TAU;

/// A command value and its first three time derivatives.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CommandSample {
    /// Position.
    pub pos: Real,
    /// Velocity (first derivative).
    pub vel: Real,
    /// Acceleration (second derivative).
    pub acc: Real,
    /// Jerk (third derivative).
    pub jerk: Real,
}

impl CommandSample {
    /// A constant value (all derivatives zero).
    pub const fn hold(pos: Real) -> Self {
        CommandSample { pos, vel: 0.0, acc: 0.0, jerk: 0.0 }
    }

    /// Whether every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.pos.is_finite() && self.vel.is_finite() && self.acc.is_finite() && self.jerk.is_finite()
    }
}

impl std::ops::Add for CommandSample {
    type Output = CommandSample;
    fn add(self, o: CommandSample) -> CommandSample {
        CommandSample {
            pos: self.pos + o.pos,
            vel: self.vel + o.vel,
            acc: self.acc + o.acc,
            jerk: self.jerk + o.jerk,
        }
    }
}

/// Smoothness of a polynomial transition from one value to another.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Smoothness {
    /// Cubic `3 s^2 - 2 s^3`: velocity zero at both ends.
    Cubic,
    /// Quintic (minimum jerk) `10 s^3 - 15 s^4 + 6 s^5`: velocity and acceleration zero at both ends.
    #[default]
    Quintic,
    /// Septic `35 s^4 - 84 s^5 + 70 s^6 - 20 s^7`: velocity, acceleration and jerk zero at both ends.
    Septic,
}

impl Smoothness {
    /// Coefficients of the normalised blend `b(s) = sum c_k s^k` on `s in [0, 1]`.
    fn coefficients(self) -> &'static [Real] {
        match self {
            Smoothness::Cubic => &[0.0, 0.0, 3.0, -2.0],
            Smoothness::Quintic => &[0.0, 0.0, 0.0, 10.0, -15.0, 6.0],
            Smoothness::Septic => &[0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0],
        }
    }
}

/// The shape of one segment, evaluated at the time since the segment's start.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum Shape {
    /// A constant `value`.
    Hold {
        /// The value held.
        value: Real,
    },
    /// A jump to `value` at the segment's start, held until its end.
    Step {
        /// The value after the jump.
        value: Real,
    },
    /// A straight line from `from` at the start to `to` at the end.
    Ramp {
        /// Value at the start.
        from: Real,
        /// Value at the end.
        to: Real,
    },
    /// `offset + amplitude sin(2 pi tau / period + phase)`, `tau` the time since the start.
    Sine {
        /// Constant offset.
        offset: Real,
        /// Amplitude.
        amplitude: Real,
        /// Period (s), positive.
        period: Real,
        /// Phase at the start (rad).
        phase: Real,
    },
    /// A smooth polynomial transition from `from` to `to` over the segment.
    Smooth {
        /// Value at the start.
        from: Real,
        /// Value at the end.
        to: Real,
        /// Which polynomial.
        smoothness: Smoothness,
    },
    /// `sum_k coefficients[k] tau^k`, `tau` the time since the start (seconds).
    Polynomial {
        /// Coefficients, constant term first.
        coefficients: Vec<Real>,
    },
}

/// One time interval `[start, end)` of a command with its shape.
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    /// Start time (s).
    pub start: Real,
    /// End time (s), `>= start`; after it the end value is held.
    pub end: Real,
    /// The shape.
    pub shape: Shape,
}

impl Segment {
    /// A segment from its times and shape.
    pub fn new(start: Real, end: Real, shape: Shape) -> Self {
        Segment { start, end, shape }
    }

    /// The segment's value and derivatives at time `t` (inside it; `t - start` is clamped to the
    /// segment's length).
    pub fn eval(&self, t: Real) -> CommandSample {
        let len = self.end - self.start;
        let tau = (t - self.start).clamp(0.0, len);
        match &self.shape {
            Shape::Hold { value } | Shape::Step { value } => CommandSample::hold(*value),
            Shape::Ramp { from, to } => {
                let v = (to - from) / len;
                CommandSample { pos: from + v * tau, vel: v, acc: 0.0, jerk: 0.0 }
            }
            Shape::Sine { offset, amplitude, period, phase } => {
                let w = TAU / period;
                let (s, c) = (w * tau + phase).sin_cos();
                CommandSample {
                    pos: offset + amplitude * s,
                    vel: amplitude * w * c,
                    acc: -amplitude * w * w * s,
                    jerk: -amplitude * w * w * w * c,
                }
            }
            Shape::Smooth { from, to, smoothness } => {
                let d = to - from;
                let b = poly_eval(smoothness.coefficients(), tau / len);
                CommandSample {
                    pos: from + d * b.pos,
                    vel: d * b.vel / len,
                    acc: d * b.acc / (len * len),
                    jerk: d * b.jerk / (len * len * len),
                }
            }
            Shape::Polynomial { coefficients } => poly_eval(coefficients, tau),
        }
    }

    /// The value held after the segment's end.
    pub fn end_value(&self) -> Real {
        match &self.shape {
            Shape::Hold { value } | Shape::Step { value } => *value,
            Shape::Ramp { to, .. } | Shape::Smooth { to, .. } => *to,
            _ => self.eval(self.end).pos,
        }
    }

    fn validate(&self, index: usize) -> Result<()> {
        let nf = |what| Err(Error::CommandNonFinite { index, what });
        if !self.start.is_finite() {
            return nf("start time");
        }
        if !self.end.is_finite() {
            return nf("end time");
        }
        if self.end < self.start {
            return Err(Error::CommandReversed { index, start: self.start, end: self.end });
        }
        let len = self.end - self.start;
        let invalid = |reason: &str| Err(Error::CommandInvalid { index, reason: reason.to_string() });
        match &self.shape {
            Shape::Hold { value } | Shape::Step { value } => {
                if !value.is_finite() {
                    return nf("value");
                }
            }
            Shape::Ramp { from, to } | Shape::Smooth { from, to, .. } => {
                if !(from.is_finite() && to.is_finite()) {
                    return nf("end values");
                }
                if len <= 0.0 {
                    return invalid("a ramp or smooth segment needs a positive duration");
                }
            }
            Shape::Sine { offset, amplitude, period, phase } => {
                if ![offset, amplitude, period, phase].iter().all(|x| x.is_finite()) {
                    return nf("sine parameters");
                }
                if *period <= 0.0 {
                    return invalid(&format!("sine period {period} must be positive"));
                }
            }
            Shape::Polynomial { coefficients } => {
                if coefficients.iter().any(|c| !c.is_finite()) {
                    return nf("polynomial coefficient");
                }
            }
        }
        Ok(())
    }
}

/// `p(x) = sum c_k x^k` and its first three derivatives by Horner's scheme.
fn poly_eval(c: &[Real], x: Real) -> CommandSample {
    // Horner on p and its derivatives together: p3 = p''' / 6 ... accumulate the Taylor
    // coefficients of p about x.
    let (mut p0, mut p1, mut p2, mut p3) = (0.0, 0.0, 0.0, 0.0);
    for &ck in c.iter().rev() {
        p3 = p3 * x + p2;
        p2 = p2 * x + p1;
        p1 = p1 * x + p0;
        p0 = p0 * x + ck;
    }
    CommandSample { pos: p0, vel: p1, acc: 2.0 * p2, jerk: 6.0 * p3 }
}

/// A command signal: an initial value, then segments in time order; between and after segments
/// the last value is held.
#[derive(Clone, Debug, PartialEq)]
pub struct Command {
    initial: Real,
    segments: Vec<Segment>,
    /// Each segment's [`Segment::end_value`], formed once (a sine's is a sine).
    end_values: Vec<Real>,
}

impl Default for Command {
    fn default() -> Self {
        Command::hold(0.0)
    }
}

impl Command {
    /// A constant command.
    pub fn hold(value: Real) -> Self {
        Command { initial: value, segments: Vec::new(), end_values: Vec::new() }
    }

    /// A command from its initial value and segments (ordered, non-overlapping; adjacent
    /// segments may share an end point).
    pub fn new(initial: Real, segments: Vec<Segment>) -> Result<Self> {
        if !initial.is_finite() {
            return Err(Error::CommandNonFinite { index: 0, what: "initial value" });
        }
        let mut previous_end = Real::NEG_INFINITY;
        for (index, s) in segments.iter().enumerate() {
            s.validate(index)?;
            if s.start < previous_end {
                return Err(Error::CommandOverlap { index, start: s.start, previous_end });
            }
            previous_end = s.end;
        }
        let end_values = segments.iter().map(Segment::end_value).collect();
        Ok(Command { initial, segments, end_values })
    }

    /// Appends a segment (builder style).
    pub fn then(self, segment: Segment) -> Result<Self> {
        let mut segments = self.segments;
        segments.push(segment);
        Command::new(self.initial, segments)
    }

    /// The initial value.
    pub fn initial(&self) -> Real {
        self.initial
    }

    /// The segments.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// The index of the last segment starting at or before `t`, if any.
    fn locate(&self, t: Real) -> Option<usize> {
        self.segments.partition_point(|s| s.start <= t).checked_sub(1)
    }

    /// The command and its derivatives at time `t`.
    pub fn eval(&self, t: Real) -> CommandSample {
        match self.locate(t) {
            None => CommandSample::hold(self.initial),
            Some(k) => {
                let s = &self.segments[k];
                if t < s.end || (t == s.end && s.start == s.end) {
                    s.eval(t)
                } else {
                    CommandSample::hold(self.end_values[k])
                }
            }
        }
    }

    /// The paper's section-5 command for y2 (our reconstruction): a step 0 -> 1 at 0.5 s, a
    /// ramp 1 -> 0 over 2.5-4.5 s, `0.5 sin(2 pi (t - 5.5) / 2)` over 5.5-9.5 s, then zero until
    /// a ramp 0 -> 1.5 over 13.5-15 s (after the redefinition of y2).
    pub fn paper_y2() -> Self {
        Command::new(
            0.0,
            vec![
                Segment::new(0.5, 2.5, Shape::Step { value: 1.0 }),
                Segment::new(2.5, 4.5, Shape::Ramp { from: 1.0, to: 0.0 }),
                Segment::new(5.5, 9.5, Shape::Sine { offset: 0.0, amplitude: 0.5, period: 2.0, phase: 0.0 }),
                Segment::new(13.5, 15.0, Shape::Ramp { from: 0.0, to: 1.5 }),
            ],
        )
        .expect("the paper's y2 command is valid")
    }

    /// The paper's section-5 command for y3: zero, a ramp 0 -> 1.5 over 10.5-12.5 s, then 1.5.
    pub fn paper_y3() -> Self {
        Command::new(0.0, vec![Segment::new(10.5, 12.5, Shape::Ramp { from: 0.0, to: 1.5 })])
            .expect("the paper's y3 command is valid")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central differences of pos, vel and acc match vel, acc and jerk at smooth points.
    fn check_derivatives(c: &Command, ts: &[Real], tol: Real) {
        let h = 1e-5;
        for &t in ts {
            let a = c.eval(t - h);
            let b = c.eval(t + h);
            let m = c.eval(t);
            let d = |x: Real, y: Real| (y - x) / (2.0 * h);
            assert!((d(a.pos, b.pos) - m.vel).abs() < tol * (1.0 + m.vel.abs()), "vel at {t}: {m:?}");
            assert!((d(a.vel, b.vel) - m.acc).abs() < tol * (1.0 + m.acc.abs()), "acc at {t}: {m:?}");
            assert!((d(a.acc, b.acc) - m.jerk).abs() < tol * (1.0 + m.jerk.abs()), "jerk at {t}: {m:?}");
        }
    }

    #[test]
    fn paper_y2_values() {
        let c = Command::paper_y2();
        assert_eq!(c.eval(0.0), CommandSample::hold(0.0));
        assert_eq!(c.eval(0.49), CommandSample::hold(0.0));
        assert_eq!(c.eval(0.5), CommandSample::hold(1.0));
        assert_eq!(c.eval(2.0), CommandSample::hold(1.0));
        let r = c.eval(3.0);
        assert!((r.pos - 0.75).abs() < 1e-15 && (r.vel + 0.5).abs() < 1e-15 && r.acc == 0.0);
        assert_eq!(c.eval(5.0), CommandSample::hold(0.0));
        let s = c.eval(6.0);
        assert!((s.pos - 0.5).abs() < 1e-12, "quarter period of 0.5 sin: {s:?}");
        assert!(s.vel.abs() < 1e-12);
        assert!((s.acc + 0.5 * std::f64::consts::PI * std::f64::consts::PI).abs() < 1e-12);
        let s0 = c.eval(5.5);
        assert!((s0.vel - 0.5 * std::f64::consts::PI).abs() < 1e-12 && s0.jerk < 0.0);
        assert!(c.eval(11.0).pos.abs() < 1e-12);
        assert!((c.eval(14.25).pos - 0.75).abs() < 1e-12);
        assert!((c.eval(14.25).vel - 1.0).abs() < 1e-12);
        assert_eq!(c.eval(16.0), CommandSample::hold(1.5));
        // queries in any order
        assert!((c.eval(3.0).pos - 0.75).abs() < 1e-15);
        assert_eq!(c.eval(0.1), CommandSample::hold(0.0));
        let y3 = Command::paper_y3();
        assert_eq!(y3.eval(10.0), CommandSample::hold(0.0));
        assert!((y3.eval(11.5).pos - 0.75).abs() < 1e-12 && (y3.eval(11.5).vel - 0.75).abs() < 1e-12);
        assert_eq!(y3.eval(17.0), CommandSample::hold(1.5));
    }

    #[test]
    fn derivatives_by_finite_differences() {
        let c = Command::new(
            0.2,
            vec![
                Segment::new(1.0, 2.0, Shape::Ramp { from: 0.2, to: -1.0 }),
                Segment::new(2.0, 4.0, Shape::Sine { offset: -1.0, amplitude: 0.3, period: 0.7, phase: 0.4 }),
                Segment::new(4.0, 5.5, Shape::Smooth { from: 0.1, to: 2.0, smoothness: Smoothness::Cubic }),
                Segment::new(
                    6.0,
                    7.0,
                    Shape::Smooth { from: 2.0, to: -1.0, smoothness: Smoothness::Quintic },
                ),
                Segment::new(7.0, 8.0, Shape::Smooth { from: -1.0, to: 0.5, smoothness: Smoothness::Septic }),
                Segment::new(8.0, 9.0, Shape::Polynomial { coefficients: vec![0.5, -1.0, 2.0, 0.7, -0.3] }),
            ],
        )
        .unwrap();
        check_derivatives(
            &c,
            &[0.5, 1.3, 1.8, 2.1, 2.9, 3.77, 4.2, 5.0, 5.7, 6.1, 6.5, 6.93, 7.2, 7.6, 8.4, 9.5],
            1e-5,
        );
    }

    #[test]
    fn smooth_segments_have_their_boundary_conditions() {
        for (sm, zero_acc, zero_jerk) in [
            (Smoothness::Cubic, false, false),
            (Smoothness::Quintic, true, false),
            (Smoothness::Septic, true, true),
        ] {
            let s = Segment::new(1.0, 3.0, Shape::Smooth { from: -0.5, to: 1.5, smoothness: sm });
            for (t, p) in [(1.0, -0.5), (3.0, 1.5)] {
                let e = s.eval(t);
                assert!((e.pos - p).abs() < 1e-14, "{sm:?} pos at {t}");
                assert!(e.vel.abs() < 1e-14, "{sm:?} vel at {t}");
                assert_eq!(e.acc.abs() < 1e-12, zero_acc, "{sm:?} acc at {t}: {}", e.acc);
                assert_eq!(e.jerk.abs() < 1e-12, zero_jerk, "{sm:?} jerk at {t}: {}", e.jerk);
            }
            // symmetric blends pass through the midpoint at mid-time with peak velocity
            let m = s.eval(2.0);
            assert!((m.pos - 0.5).abs() < 1e-14);
            let peak = match sm {
                Smoothness::Cubic => 1.5,
                Smoothness::Quintic => 1.875,
                Smoothness::Septic => 2.1875,
            };
            assert!((m.vel - 2.0 * peak / 2.0).abs() < 1e-12, "{sm:?} peak velocity {}", m.vel);
        }
    }

    #[test]
    fn polynomial_closed_form() {
        // p = 1 + 2 t - 3 t^2 + 4 t^3 - t^4
        let s = Segment::new(0.0, 10.0, Shape::Polynomial { coefficients: vec![1.0, 2.0, -3.0, 4.0, -1.0] });
        let t: Real = 1.7;
        let e = s.eval(t);
        assert!((e.pos - (1.0 + 2.0 * t - 3.0 * t * t + 4.0 * t.powi(3) - t.powi(4))).abs() < 1e-12);
        assert!((e.vel - (2.0 - 6.0 * t + 12.0 * t * t - 4.0 * t.powi(3))).abs() < 1e-12);
        assert!((e.acc - (-6.0 + 24.0 * t - 12.0 * t * t)).abs() < 1e-12);
        assert!((e.jerk - (24.0 - 24.0 * t)).abs() < 1e-12);
    }

    #[test]
    fn holds_between_and_after_segments() {
        let c = Command::new(
            3.0,
            vec![
                Segment::new(1.0, 2.0, Shape::Sine { offset: 1.0, amplitude: 2.0, period: 4.0, phase: 0.0 }),
                Segment::new(5.0, 5.0, Shape::Step { value: -2.0 }),
            ],
        )
        .unwrap();
        assert_eq!(c.eval(0.5), CommandSample::hold(3.0));
        // quarter period of the sine at its end: 1 + 2 sin(pi / 2) = 3
        assert!((c.eval(3.0).pos - 3.0).abs() < 1e-14 && c.eval(3.0).vel == 0.0);
        assert_eq!(c.eval(5.0), CommandSample::hold(-2.0));
        assert_eq!(c.eval(50.0), CommandSample::hold(-2.0));
    }

    #[test]
    fn invalid_commands_are_errors() {
        let ramp = |a, b| Segment::new(a, b, Shape::Ramp { from: 0.0, to: 1.0 });
        assert!(matches!(
            Command::new(0.0, vec![ramp(2.0, 1.0)]),
            Err(Error::CommandReversed { index: 0, .. })
        ));
        assert!(matches!(
            Command::new(0.0, vec![ramp(0.0, 2.0), ramp(1.0, 3.0)]),
            Err(Error::CommandOverlap { index: 1, .. })
        ));
        assert!(matches!(
            Command::new(0.0, vec![ramp(1.0, 1.0)]),
            Err(Error::CommandInvalid { index: 0, .. })
        ));
        assert!(matches!(Command::new(Real::NAN, vec![]), Err(Error::CommandNonFinite { .. })));
        let sine =
            Segment::new(0.0, 1.0, Shape::Sine { offset: 0.0, amplitude: 1.0, period: 0.0, phase: 0.0 });
        assert!(matches!(Command::new(0.0, vec![sine]), Err(Error::CommandInvalid { index: 0, .. })));
        assert!(Command::new(0.0, vec![ramp(0.0, 1.0), ramp(1.0, 2.0)]).is_ok());
    }
}
