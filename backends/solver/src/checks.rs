//! Input checks and state bookkeeping that every stepper shares: state lengths,
//! non-finite values, stop times, times inside the last step, and the state
//! replacement behind [`Stepper::set_state`](crate::Stepper::set_state) and
//! [`Stepper::reset`](crate::Stepper::reset).
use std::any::Any;

use crate::SolverError;

/// Relative slack under which a time counts as inside the last step (scaled by
/// `max(|t|, 1)`), so that round-off in `t + h` does not refuse the step's own ends.
pub const IN_STEP_SLACK: f64 = 1e-12;

/// Check that every component of `y` is finite; the error names the first that is not.
pub fn check_finite(t: f64, y: &[f64]) -> Result<(), SolverError> {
    match y.iter().position(|v| !v.is_finite()) {
        Some(component) => Err(SolverError::NonFinite { t, component }),
        None => Ok(()),
    }
}

/// Check the initial state of an `init`: `y0` has the problem's dimension `n` and
/// is finite.
pub fn check_initial(t0: f64, y0: &[f64], n: usize) -> Result<(), SolverError> {
    if y0.len() != n {
        return Err(SolverError::invalid(
            "y0",
            format!("length {}", y0.len()),
            format!("length {n} (the problem's dimension)"),
        ));
    }
    check_finite(t0, y0)
}

/// Check that a state argument `y` (of `set_state`, `reset`, `interpolate`) has
/// length `n`.
pub fn check_state_len(y: &[f64], n: usize) -> Result<(), SolverError> {
    if y.len() != n {
        return Err(SolverError::invalid(
            "y",
            format!("length {}", y.len()),
            format!("length {n}"),
        ));
    }
    Ok(())
}

/// Check that a time argument (`field` names it: `"t0"`, `"t"`) is finite.
pub fn check_time(field: &'static str, t: f64) -> Result<(), SolverError> {
    if !t.is_finite() {
        return Err(SolverError::invalid(field, t, "a finite time"));
    }
    Ok(())
}

/// Check a stop time against the current time `t`: finite and not before `t`
/// (integration runs forward).
pub fn check_stop(t: f64, t_stop: f64) -> Result<(), SolverError> {
    if !t_stop.is_finite() || t_stop < t {
        return Err(SolverError::invalid(
            "t_stop",
            t_stop,
            format!("a finite time >= the current time {t} (integration runs forward)"),
        ));
    }
    Ok(())
}

/// Check that `t` lies inside the last step `[t_prev, t_now]` (with a slack of
/// [`IN_STEP_SLACK`]) and that there is a last step (`t_prev != t_now`).
pub fn check_in_step(t_prev: f64, t_now: f64, t: f64) -> Result<(), SolverError> {
    let slack = IN_STEP_SLACK * t_now.abs().max(1.0);
    if !(t >= t_prev - slack && t <= t_now + slack) || t_prev == t_now {
        return Err(SolverError::invalid(
            "t",
            t,
            format!("a time inside the last step [{t_prev}, {t_now}]"),
        ));
    }
    Ok(())
}

/// The checked part of [`Stepper::set_state`](crate::Stepper::set_state): `y` has
/// the length of `state` and is finite at the current time `t`, and is copied into
/// `state`. On error `state` is unchanged. The stepper restarts afterwards.
pub fn replace_state(t: f64, state: &mut [f64], y: &[f64]) -> Result<(), SolverError> {
    check_state_len(y, state.len())?;
    check_finite(t, y)?;
    state.copy_from_slice(y);
    Ok(())
}

/// The message of a caught panic payload (a `&str` or a `String`), for the typed
/// errors of backends that catch panics in the problem's functions.
pub fn panic_message(p: &(dyn Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "non-string panic payload".to_string()
    }
}
