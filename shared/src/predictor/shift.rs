//! The horizon arithmetic of formulation §3: packet age, horizon index, extrapolation.
//!
//! A packet sent at tick t0 and used at tick t1 has age g = t1 - t0 (at least 1: a packet
//! sent at t is delivered at the start of t + 1). Its horizon holds the sender's planned
//! accelerations at ticks t0 + 1 .. t0 + N, so the receiver's step k (tick t1 + k) reads
//! horizon index h = g + k - 1, and the horizon covers step k while h <= N - 1. Beyond it,
//! DHMPC extends the line through the last two values, evaluated at the step's own index.
//! The GP is queried on the sender's time axis, where its newest sample (tick t0) is 0:
//! tick t1 + k is (g + k) ts seconds.
//!
//! These are the only places the off-by-one conventions live; everything is saturating
//! integer arithmetic, so any tick pair is well defined.

/// Age g of a packet sent at `tick_sent`, read at `tick`: `tick - tick_sent`, at least 1.
///
/// A packet cannot be used before the tick after it was sent; a packet that claims to be
/// younger (same tick, or a send tick in the future) is read as age 1, i.e. as if it had
/// just been delivered.
pub fn packet_age(tick: u64, tick_sent: u64) -> u64 {
    tick.saturating_sub(tick_sent).max(1)
}

/// Horizon index h = g + k - 1 of step `k` for a packet of age `age` (an age of 0 is read
/// as 1; saturates at `u64::MAX`).
pub fn horizon_index(age: u64, k: usize) -> u64 {
    age.max(1).saturating_add(k as u64) - 1
}

/// The horizon value at index `h`, if the horizon covers it (`h <= len - 1`).
pub fn covered(horizon: &[f64], h: u64) -> Option<f64> {
    usize::try_from(h)
        .ok()
        .and_then(|h| horizon.get(h))
        .copied()
}

/// DHMPC's extrapolation past the horizon's end (length M = `horizon.len()`, index
/// `h >= M`): `clamp(horizon[M-1] + (h - M + 1) (horizon[M-1] - horizon[M-2]), a_min,
/// a_max)`, the line through the last two values at the step's own index; a horizon of
/// one value is extended flat.
///
/// `None` for an empty horizon or non-finite last values (the step then runs ACC). An
/// `h` below M - 1 is read as M - 1 (the function is meant for `h >= M`).
pub fn extrapolate(horizon: &[f64], h: u64, a_min: f64, a_max: f64) -> Option<f64> {
    let m = horizon.len();
    let last = *horizon.last()?;
    let slope = if m >= 2 { last - horizon[m - 2] } else { 0.0 };
    if !(last.is_finite() && slope.is_finite()) {
        return None;
    }
    let beyond = h.saturating_sub(m as u64 - 1) as f64;
    Some(clamp(last + beyond * slope, a_min, a_max))
}

/// GP query time of step `k` for a packet of age `age`: `(g + k) ts` seconds after the
/// sender's newest sample (the integer sum is formed first, then multiplied by `ts`).
pub fn gp_time(age: u64, k: usize, ts: f64) -> f64 {
    age.max(1).saturating_add(k as u64) as f64 * ts
}

/// `x` limited to `[lo, hi]`, without `f64::clamp`'s panics: with `lo > hi` the result is
/// `hi`; a NaN `x` gives `lo` (callers check finiteness first).
pub fn clamp(x: f64, lo: f64, hi: f64) -> f64 {
    x.max(lo).min(hi)
}
