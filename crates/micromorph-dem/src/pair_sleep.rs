//! Skipping pairs that cannot touch yet.
//!
//! Out of contact, a candidate pair is rejected before any solve: when its bounding spheres
//! are apart, or along the direction that separated it last. On a settled bed of ellipsoids
//! those rejections are 3.6 of the 6.3 candidate pairs of each grain, every step. Each gives a
//! gap `g` (m) between two supporting planes, a lower bound on the pair's distance. A
//! supporting plane of a grain moves by at most its support drift in a step
//! (`Ellipsoid::support_drift`: move, turn and growth), so the gap cannot close before the
//! engine's `travel`, the running sum of twice the largest drift of any grain, has grown by
//! `g`. The pair sleeps until it has grown by `g/2` (a factor of two against the round-off of
//! both), and is skipped until then with the result the rejection gave: no force, the same
//! status. Nothing else changes, so a run gives the same forces as one without sleep.
//!
//! The sleep is kept in the pair's history, whose tangential slot is read only in contact:
//! `tangential.x` is the `travel` the pair wakes at (0 for a pair never put to sleep, which
//! is then awake, as `travel ≥ 0`), `tangential.y` is 1 when the rejection was the closed form
//! of two spheres. Checkpoints keep both histories and `travel`, so a resumed run skips the
//! same pairs. A bed of exact spheres keeps no sleep (its rejection is one bounding-sphere
//! test, cheaper than the bookkeeping): its step counts no drift and wakes every pair on entry.

use glam::DVec3;
use micromorph_contact::ContactHistory;
use micromorph_geometry::ContactStatus;

/// The share of its gap a pair sleeps for.
const SHARE_OF_GAP: f64 = 0.5;

/// True when the pair of history `h` is out of contact and asleep at `travel` (m).
#[inline(always)]
pub(crate) fn asleep(h: &ContactHistory, travel: f64) -> bool {
    h.normal == DVec3::ZERO && travel < h.tangential.x
}

/// The status of the rejection that put the pair of `h` to sleep.
#[inline(always)]
pub(crate) fn status(h: &ContactHistory) -> ContactStatus {
    if h.tangential.y == 1.0 {
        ContactStatus::ClosedForm
    } else {
        ContactStatus::Separated
    }
}

/// Puts an out-of-contact pair found `gap` (m) apart at `travel` (m) to sleep; its rejection
/// had `status`.
#[inline(always)]
pub(crate) fn put_to_sleep(h: &mut ContactHistory, travel: f64, gap: f64, status: ContactStatus) {
    let closed_form = if status == ContactStatus::ClosedForm {
        1.0
    } else {
        0.0
    };
    h.tangential = DVec3::new(travel + SHARE_OF_GAP * gap, closed_form, 0.0);
}

/// Wakes every pair (the drift since their sleep began is unknown).
pub(crate) fn wake_all(hist: &mut [ContactHistory]) {
    for h in hist.iter_mut().filter(|h| h.normal == DVec3::ZERO) {
        h.tangential = DVec3::ZERO;
    }
}
