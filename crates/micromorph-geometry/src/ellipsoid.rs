//! The ellipsoid shape: pose, shape matrix, support function, mass properties.

use glam::{DMat3, DQuat, DVec3};

use crate::Aabb;

/// Largest accepted magnitude of a semi-axis or a centre coordinate (m).
///
/// Inside this range every intermediate of the contact routines stays far from f64 overflow
/// (products of two lengths, divided by a third), so they can promise finite results.
pub const MAX_LENGTH: f64 = 1e30;
/// Smallest accepted semi-axis (m).
pub const MIN_LENGTH: f64 = 1e-30;

/// Why an [`Ellipsoid`] could not be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ShapeError {
    /// A value is NaN or infinite.
    #[error("{field} is not finite: {value:?}")]
    NonFinite {
        /// Which input (`center`, `semi_axes`, `quat_wxyz`).
        field: &'static str,
        /// The offending values.
        value: Vec<f64>,
    },
    /// A semi-axis is zero, negative or outside `[MIN_LENGTH, MAX_LENGTH]`.
    #[error(
        "semi_axes[{index}] = {value:e} m is not allowed: semi-axes must lie in [1e-30, 1e30] m"
    )]
    SemiAxis {
        /// 0, 1 or 2 (body x, y, z).
        index: usize,
        /// The offending value (m).
        value: f64,
    },
    /// A centre coordinate is beyond `MAX_LENGTH`.
    #[error("center[{index}] = {value:e} m is not allowed: |coordinates| must be at most 1e30 m")]
    Center {
        /// 0, 1 or 2 (world x, y, z).
        index: usize,
        /// The offending value (m).
        value: f64,
    },
    /// A plane normal is the zero vector.
    #[error("normal = {0:?} is the zero vector: a plane needs a direction")]
    ZeroNormal([f64; 3]),
    /// The quaternion has zero (or denormal) norm and cannot be normalised.
    #[error("quat_wxyz = {0:?} has zero norm: it cannot be normalised to a rotation")]
    ZeroQuaternion([f64; 4]),
}

/// `1/√n2`, the factor that scales a vector or quaternion of squared length `n2` to unit length,
/// when `n2` is within 1e-8 of one: one Newton step from 1, exact to round-off there, with no
/// root or division. `None` further away (the caller normalises, checking for zero).
#[inline(always)]
pub(crate) fn near_unit_scale(n2: f64) -> Option<f64> {
    ((n2 - 1.0).abs() < 1e-8).then_some(1.5 - 0.5 * n2)
}

/// A rigid ellipsoid.
///
/// Semi-axes `(a1, a2, a3)` lie along the body x, y, z axes; the unit quaternion rotates body
/// coordinates to world coordinates. The world shape matrix `M = R diag(a1², a2², a3²) Rᵀ` is
/// cached, so the contact routines never recompute it: the surface is `(x−c)ᵀ M⁻¹ (x−c) = 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
// 128 bytes on two whole cache lines rather than straddling three: a pair loop reads its
// partner's shape from two line fills. In this order (`repr(C)` keeps it), the centre and the
// semi-axes fill the first 48 bytes: all that a pair of spheres reads, from one line.
#[repr(C, align(64))]
pub struct Ellipsoid {
    center: DVec3,
    semi_axes: DVec3,
    /// Upper triangle of the world shape matrix (m²): M₀₀, M₀₁, M₀₂, M₁₁, M₁₂, M₂₂. M is
    /// symmetric bit for bit, so six numbers hold it exactly; 128 bytes per grain instead of 224
    /// keep large beds in cache (the rotation is rebuilt from the quaternion when asked for).
    shape: [f64; 6],
    orientation: DQuat,
}

fn check_finite(field: &'static str, v: &[f64]) -> Result<(), ShapeError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(ShapeError::NonFinite {
            field,
            value: v.to_vec(),
        })
    }
}

impl Ellipsoid {
    /// How many leading bytes of an `Ellipsoid` hold its centre and semi-axes (in one cache
    /// line): all that the closed form of two spheres and the bounding-sphere test read, so a
    /// loop over spheres may prefetch just these.
    pub const CENTER_AND_AXES_BYTES: usize = 48;

    /// An ellipsoid with centre `center` (m, world), orientation `orientation` (body to world;
    /// normalised here, so round-off away from unit length is fine) and semi-axes `semi_axes`
    /// (m, along body x, y, z).
    pub fn new(center: DVec3, orientation: DQuat, semi_axes: DVec3) -> Result<Self, ShapeError> {
        // The common case, an integrator's pose (every grain, every step), in a few comparisons,
        // each false for a NaN: a valid centre and semi-axes and a near-unit quaternion. Its
        // result is the one the checks below would give. Anything else takes them, for the
        // error that names the field.
        let n2 = orientation.length_squared();
        if let Some(scale) = near_unit_scale(n2)
            && center.abs().cmple(DVec3::splat(MAX_LENGTH)).all()
            && semi_axes.cmpge(DVec3::splat(MIN_LENGTH)).all()
            && semi_axes.cmple(DVec3::splat(MAX_LENGTH)).all()
        {
            return Ok(Self::from_valid(center, orientation * scale, semi_axes));
        }
        Self::new_checked(center, orientation, semi_axes)
    }

    /// [`Ellipsoid::new`] one field at a time: the error names the first that is invalid.
    fn new_checked(
        center: DVec3,
        orientation: DQuat,
        semi_axes: DVec3,
    ) -> Result<Self, ShapeError> {
        check_finite("center", &center.to_array())?;
        check_finite("semi_axes", &semi_axes.to_array())?;
        let q = orientation;
        let wxyz = [q.w, q.x, q.y, q.z];
        check_finite("quat_wxyz", &wxyz)?;
        for (index, value) in semi_axes.to_array().into_iter().enumerate() {
            if !(MIN_LENGTH..=MAX_LENGTH).contains(&value) {
                return Err(ShapeError::SemiAxis { index, value });
            }
        }
        Self::check_center(center)?;
        let n2 = q.length_squared();
        // (Near unit length: one Newton step, as above.)
        let unit = if let Some(scale) = near_unit_scale(n2) {
            q * scale
        } else {
            let norm = n2.sqrt();
            if norm <= 1e-150 {
                return Err(ShapeError::ZeroQuaternion(wxyz));
            }
            q / norm
        };
        Ok(Self::from_valid(center, unit, semi_axes))
    }

    /// The ellipsoid of a checked centre, unit quaternion and semi-axes.
    #[inline(always)]
    fn from_valid(center: DVec3, orientation: DQuat, semi_axes: DVec3) -> Self {
        let mut e = Ellipsoid {
            center,
            orientation,
            semi_axes,
            shape: [0.0; 6],
        };
        e.update_matrices();
        e
    }

    /// A sphere of radius `radius` (m) centred at `center`.
    pub fn sphere(center: DVec3, radius: f64) -> Result<Self, ShapeError> {
        Self::new(center, DQuat::IDENTITY, DVec3::splat(radius))
    }

    fn check_center(center: DVec3) -> Result<(), ShapeError> {
        for (index, value) in center.to_array().into_iter().enumerate() {
            if value.abs() > MAX_LENGTH {
                return Err(ShapeError::Center { index, value });
            }
        }
        Ok(())
    }

    fn update_matrices(&mut self) {
        if self.is_sphere() {
            // M = a² I exactly, whatever the orientation.
            let a2 = self.semi_axes.x * self.semi_axes.x;
            self.shape = [a2, 0.0, 0.0, a2, 0.0, a2];
            return;
        }
        let r = DMat3::from_quat(self.orientation);
        let a2 = self.semi_axes * self.semi_axes;
        // M = R diag(a²) Rᵀ, each entry of the upper triangle summed once, M_ij = Σ_k R_ik a_k² R_jk:
        // symmetric by construction, with half the products of the full matrix product.
        let (x, y, z) = (r.x_axis, r.y_axis, r.z_axis); // the body axes: R_ik = axis_k[i]
        let (xa, ya, za) = (x * a2.x, y * a2.y, z * a2.z);
        self.shape = [
            xa.x * x.x + ya.x * y.x + za.x * z.x,
            xa.x * x.y + ya.x * y.y + za.x * z.y,
            xa.x * x.z + ya.x * y.z + za.x * z.z,
            xa.y * x.y + ya.y * y.y + za.y * z.y,
            xa.y * x.z + ya.y * y.z + za.y * z.z,
            xa.z * x.z + ya.z * y.z + za.z * z.z,
        ];
    }

    /// Moves the body to a new pose (centre in m, orientation body to world, renormalised).
    /// The result is [`Ellipsoid::new`]'s for the new pose, to the bit; on an error the body is
    /// left as it was.
    #[inline]
    pub fn set_pose(&mut self, center: DVec3, orientation: DQuat) -> Result<(), ShapeError> {
        // A sphere's shape matrix does not turn with it: only the centre and the orientation
        // change, and the rest of the body (its second cache line but the orientation) is
        // neither rebuilt nor rewritten. A DEM moves every grain every step; for spheres this
        // made the integration pass a fifth cheaper (docs/performance.md). The checks are
        // those of `new`'s common case; anything else takes `new`.
        if self.is_sphere()
            && let Some(scale) = near_unit_scale(orientation.length_squared())
            && center.abs().cmple(DVec3::splat(MAX_LENGTH)).all()
        {
            self.center = center;
            self.orientation = orientation * scale;
            return Ok(());
        }
        *self = Self::new(center, orientation, self.semi_axes)?;
        Ok(())
    }

    /// Whether a grain may take the pose `center` (m, world), `orientation` (body to world):
    /// whether [`Ellipsoid::new`] with valid semi-axes, and [`Ellipsoid::set_pose`], accept it.
    /// A DEM that moves spheres without rewriting their shapes checks each pose with this.
    #[inline]
    pub fn pose_is_valid(center: DVec3, orientation: DQuat) -> bool {
        // `new`'s common case, then its checks (which do not depend on the semi-axes).
        (near_unit_scale(orientation.length_squared()).is_some()
            && center.abs().cmple(DVec3::splat(MAX_LENGTH)).all())
            || Self::new_checked(center, orientation, DVec3::ONE).is_ok()
    }

    /// Centre (m, world).
    pub fn center(&self) -> DVec3 {
        self.center
    }
    /// Unit quaternion, body to world.
    pub fn orientation(&self) -> DQuat {
        self.orientation
    }
    /// Semi-axes along body x, y, z (m).
    pub fn semi_axes(&self) -> DVec3 {
        self.semi_axes
    }
    /// Rotation matrix, body to world: its columns are the body axes in world coordinates.
    pub fn rotation(&self) -> DMat3 {
        DMat3::from_quat(self.orientation)
    }
    /// World shape matrix `M = R diag(a1², a2², a3²) Rᵀ` (m²).
    pub fn shape_matrix(&self) -> DMat3 {
        let [m00, m01, m02, m11, m12, m22] = self.shape;
        DMat3::from_cols(
            DVec3::new(m00, m01, m02),
            DVec3::new(m01, m11, m12),
            DVec3::new(m02, m12, m22),
        )
    }
    /// True when all three semi-axes are exactly equal: the closed-form sphere paths apply.
    pub fn is_sphere(&self) -> bool {
        self.semi_axes.x == self.semi_axes.y && self.semi_axes.y == self.semi_axes.z
    }
    /// Smallest semi-axis (m): the length scale of every relative tolerance.
    pub fn min_semi_axis(&self) -> f64 {
        self.semi_axes.min_element()
    }
    /// Radius of the smallest sphere about the centre that contains the body (m).
    pub fn bounding_radius(&self) -> f64 {
        self.semi_axes.max_element()
    }

    /// An upper bound (m) on how far any supporting plane moves from this body to `to`:
    /// `|h_to(n) − h_self(n)| ≤ |Δc| + maxᵢ|Δaᵢ| + a_max · 2 sin(θ/2)` for every unit `n`, with
    /// `θ` the rotation between the two orientations and `a_max` this body's largest semi-axis
    /// (`√(nᵀMn) = |diag(a) Rᵀn|`, and `|R₁ − R₂| = 2 sin(θ/2)`). `2 sin(θ/2)` is bounded by
    /// `2 min(|q₁ − q₂|, |q₁ + q₂|)` (`= 4 sin(θ/4)`), which is exactly zero for the same
    /// orientation; a sphere's planes do not turn at all. The move and the turn are summed
    /// under one root, `x + y ≤ √(2(x² + y²))`. Two bodies whose supporting planes along some
    /// direction are a gap `g` apart cannot touch before the drifts of the two, summed over the
    /// steps, reach `g`: what lets a DEM engine skip a far pair for many steps.
    pub fn support_drift(&self, to: &Ellipsoid) -> f64 {
        let (rigid2, grow) = self.support_drift_parts(to);
        rigid2.sqrt() + grow
    }

    /// The two parts of [`Ellipsoid::support_drift`] `= √r + g`: `r` (m²), the square of the
    /// rigid part (`2(|Δc|² + (2 a_max chord)²)`, or `|Δc|²` for two spheres), and `g` (m),
    /// the largest change of a semi-axis. For many bodies, `√(max r) + max g` bounds every
    /// drift with one root.
    pub fn support_drift_parts(&self, to: &Ellipsoid) -> (f64, f64) {
        let grow = (to.semi_axes - self.semi_axes).abs().max_element();
        let turns = !(self.is_sphere() && to.is_sphere());
        let rigid2 = rigid_drift_squared(
            (self.center, self.orientation),
            (to.center, to.orientation),
            turns.then(|| self.bounding_radius()),
        );
        (rigid2, grow)
    }

    /// Support function `h(n) = n·c + √(nᵀMn)` (m) for a unit direction `n` (world).
    pub fn support(&self, n: DVec3) -> f64 {
        n.dot(self.center) + n.dot(self.shape_matrix() * n).sqrt()
    }

    /// The surface point whose outward unit normal is `n`: `c + Mn/√(nᵀMn)` (m, world).
    pub fn support_point(&self, n: DVec3) -> DVec3 {
        let mn = self.shape_matrix() * n;
        self.center + mn / n.dot(mn).sqrt()
    }

    /// Radius-of-curvature tensor at the surface point with unit normal `n` (m, world frame).
    ///
    /// It is the derivative of the support point with respect to the normal,
    /// `W = M/σ − (Mn)(Mn)ᵀ/σ³` with `σ = √(nᵀMn)`: symmetric, `W n = 0`, and restricted to the
    /// tangent plane its eigenvalues are the two principal radii of curvature.
    pub fn radius_of_curvature(&self, n: DVec3) -> DMat3 {
        let mn = self.shape_matrix() * n;
        let sigma = n.dot(mn).sqrt();
        crate::contact::curvature_tensor(self.shape_matrix(), mn / sigma, 1.0 / sigma)
    }

    /// True when `x` (m, world) lies inside or on the surface.
    pub fn contains(&self, x: DVec3) -> bool {
        let local = self.rotation().transpose() * (x - self.center);
        (local / self.semi_axes).length_squared() <= 1.0
    }

    /// Volume `4/3 π a1 a2 a3` (m³).
    pub fn volume(&self) -> f64 {
        4.0 / 3.0 * std::f64::consts::PI * self.semi_axes.element_product()
    }

    /// Mass for a density in kg/m³ (kg).
    pub fn mass(&self, density: f64) -> f64 {
        density * self.volume()
    }

    /// Principal moments of inertia about the body x, y, z axes through the centre (kg m²):
    /// `m/5 · (a2² + a3², a1² + a3², a1² + a2²)`.
    pub fn principal_inertia(&self, density: f64) -> DVec3 {
        let m = self.mass(density);
        let s = self.semi_axes * self.semi_axes;
        DVec3::new(s.y + s.z, s.x + s.z, s.x + s.y) * (m / 5.0)
    }

    /// Tight axis-aligned bounding box (m, world): half-extent `√M_ii` along world axis i.
    pub fn aabb(&self) -> Aabb {
        let m = self.shape_matrix();
        let half = DVec3::new(m.x_axis.x, m.y_axis.y, m.z_axis.z).map(f64::sqrt);
        Aabb {
            min: self.center - half,
            max: self.center + half,
        }
    }
}

/// The square (m²) of the rigid part of [`Ellipsoid::support_drift`] for a body of largest
/// semi-axis `turning` (`None`: a sphere, whose supporting planes do not turn) moved from pose
/// `from` to pose `to` (centre in m, unit orientation): `2(|Δc|² + (2 a chord)²)`, or `|Δc|²`.
#[inline]
pub fn rigid_drift_squared(from: (DVec3, DQuat), to: (DVec3, DQuat), turning: Option<f64>) -> f64 {
    let shift2 = (to.0 - from.0).length_squared();
    match turning {
        None => shift2,
        Some(a) => {
            let (q1, q2) = (from.1, to.1);
            let chord2 = (q1 - q2).length_squared().min((q1 + q2).length_squared());
            2.0 * (shift2 + 4.0 * a * a * chord2)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The centre and semi-axes lie in the leading bytes that `CENTER_AND_AXES_BYTES` names, and
    /// those fit one cache line of an aligned shape.
    #[test]
    fn the_centre_and_semi_axes_lead_the_layout() {
        use std::mem::{offset_of, size_of};
        let end = |offset: usize| offset + size_of::<DVec3>();
        let lead = end(offset_of!(Ellipsoid, center)).max(end(offset_of!(Ellipsoid, semi_axes)));
        assert_eq!(lead, Ellipsoid::CENTER_AND_AXES_BYTES);
        assert!(Ellipsoid::CENTER_AND_AXES_BYTES <= 64 && align_of::<Ellipsoid>() == 64);
        assert_eq!(size_of::<Ellipsoid>(), 128);
    }

    /// The quick path of `new` gives what the field-by-field checks give: the same ellipsoid
    /// or the same error, at and beyond every limit, for NaN and infinity, and for quaternions
    /// near and far from unit length.
    #[test]
    fn the_quick_path_of_new_agrees_with_the_checks() {
        let q = DQuat::from_euler(glam::EulerRot::ZYX, 0.3, -0.7, 1.1);
        let quats = near_and_far_from_unit(q);
        let values = [
            0.0,
            -2.5,
            1e-3,
            MIN_LENGTH,
            MIN_LENGTH * 0.999,
            MAX_LENGTH,
            MAX_LENGTH * 1.001,
            -MAX_LENGTH,
            f64::INFINITY,
            f64::NAN,
        ];
        let mut accepted = 0;
        for &q in &quats {
            for &v in &values {
                for k in 0..3 {
                    let mut c = DVec3::new(1.0, -2.0, 0.5);
                    let mut a = DVec3::new(3.0, 2.0, 1.0);
                    c[k] = v;
                    a[k] = v;
                    for (c, a) in [(c, DVec3::new(3.0, 2.0, 1.0)), (DVec3::ZERO, a)] {
                        let quick = Ellipsoid::new(c, q, a);
                        // (Compared as printed: an error's NaN is not equal to itself.)
                        let checked = Ellipsoid::new_checked(c, q, a);
                        assert_eq!(format!("{quick:?}"), format!("{checked:?}"), "{c} {q} {a}");
                        accepted += quick.is_ok() as usize;
                    }
                }
            }
        }
        assert!(accepted > 100, "only {accepted} accepted");
    }

    /// The unit `q` scaled to lengths on the quick path of `new` (within 1e-8 of one), just off
    /// it, far from it, to zero and to NaN.
    fn near_and_far_from_unit(q: DQuat) -> [DQuat; 6] {
        [
            q,
            q * (1.0 + 4e-9),
            q * (1.0 + 1e-8),
            q * 3.0,
            q * 0.0,
            q * f64::NAN,
        ]
    }

    /// `pose_is_valid` says whether `new` accepts the pose, for valid semi-axes of either
    /// shape: at and past the centre's limits, for NaN and infinity in any coordinate, and for
    /// quaternions near and far from unit length, zero and NaN.
    #[test]
    fn pose_is_valid_is_whether_new_accepts_the_pose() {
        let quats = near_and_far_from_unit(DQuat::from_euler(glam::EulerRot::ZYX, 0.9, -0.2, 0.4));
        let coordinates = [
            0.0,
            -3.5,
            MAX_LENGTH,
            -MAX_LENGTH * 1.001,
            f64::INFINITY,
            f64::NAN,
        ];
        let (mut valid, mut invalid) = (0, 0);
        for axes in [DVec3::splat(0.5), DVec3::new(3.0, 2.0, 1.0)] {
            for &q in &quats {
                for &x in &coordinates {
                    for k in 0..3 {
                        let mut c = DVec3::new(1.0, -2.0, 0.5);
                        c[k] = x;
                        let accepted = Ellipsoid::new(c, q, axes).is_ok();
                        assert_eq!(Ellipsoid::pose_is_valid(c, q), accepted, "{c} {q}");
                        if accepted {
                            valid += 1;
                        } else {
                            invalid += 1;
                        }
                    }
                }
            }
        }
        assert!(
            valid > 20 && invalid > 20,
            "{valid} valid, {invalid} invalid"
        );
    }

    /// `set_pose` gives what `new` gives for the new pose, to the bit, or the same error with
    /// the body left as it was: for a sphere (moved in place) and an ellipsoid (rebuilt), from
    /// a pose of its own, to centres and quaternions near and past every limit.
    #[test]
    fn set_pose_is_new_to_the_bit() {
        let q = DQuat::from_euler(glam::EulerRot::ZYX, 0.3, -0.7, 1.1);
        let quats = near_and_far_from_unit(DQuat::from_euler(glam::EulerRot::ZYX, -1.2, 0.4, 2.0));
        let coordinates = [
            0.7,
            -MAX_LENGTH,
            MAX_LENGTH * 1.001,
            f64::INFINITY,
            f64::NAN,
        ];
        let mut moved = 0;
        for axes in [DVec3::splat(2e-3), DVec3::new(3.0, 2.0, 1.0)] {
            let start = Ellipsoid::new(DVec3::new(1.0, -2.0, 0.5), q, axes).unwrap();
            for &to_q in &quats {
                for &x in &coordinates {
                    let to_c = DVec3::new(x, 0.25, -4.0);
                    let mut e = start;
                    let result = e.set_pose(to_c, to_q);
                    let want = Ellipsoid::new(to_c, to_q, axes);
                    assert_eq!(
                        format!("{result:?}"),
                        format!("{:?}", want.as_ref().map(|_| ()))
                    );
                    match want {
                        // (`==` on every field: the same bits for these finite values.)
                        Ok(want) => {
                            assert_eq!(e, want, "{axes} to {to_c} {to_q}");
                            moved += 1;
                        }
                        Err(_) => assert_eq!(e, start, "a failed move changed the body"),
                    }
                }
            }
        }
        // Two shapes, four quaternions that normalise (two on the quick path), two centres.
        assert_eq!(moved, 2 * 4 * 2, "the cases accepted");
    }

    fn body() -> Ellipsoid {
        let q = DQuat::from_euler(glam::EulerRot::ZYX, 0.3, -0.7, 1.1);
        Ellipsoid::new(DVec3::new(1.0, -2.0, 0.5), q, DVec3::new(3.0, 2.0, 1.0)).unwrap()
    }

    #[test]
    fn support_point_lies_on_surface_with_given_normal() {
        let e = body();
        for n in [
            DVec3::X,
            DVec3::new(1.0, 2.0, -3.0).normalize(),
            DVec3::NEG_Z,
        ] {
            let p = e.support_point(n);
            let local = e.rotation().transpose() * (p - e.center());
            assert!(((local / e.semi_axes()).length_squared() - 1.0).abs() < 1e-14);
            // The outward normal of the surface there is ∝ M⁻¹(p − c).
            let grad = e.shape_matrix().inverse() * (p - e.center());
            assert!((grad.normalize() - n).length() < 1e-12);
            assert!((e.support(n) - n.dot(p)).abs() < 1e-12);
        }
    }

    /// The drift bounds the change of the support function over many directions, for moves,
    /// turns (small and large) and growth, and is within √2 of a pure move.
    #[test]
    fn support_drift_bounds_every_supporting_plane() {
        let e = body();
        let dirs: Vec<DVec3> = (0..200)
            .map(|k| {
                let (t, p) = (k as f64 * 0.7, k as f64 * 1.3);
                DVec3::new(t.cos() * p.sin(), t.sin() * p.sin(), p.cos()).normalize()
            })
            .collect();
        let turns = [0.0, 1e-6, 1e-3, 0.5, 3.0];
        for (k, &angle) in turns.iter().enumerate() {
            let q = DQuat::from_axis_angle(DVec3::new(1.0, -2.0, 0.5).normalize(), angle)
                * e.orientation();
            let grow = DVec3::new(0.0, 1e-3 * k as f64, -2e-4);
            let to = Ellipsoid::new(
                e.center() + DVec3::new(1e-3, -2e-3, 5e-4),
                q,
                e.semi_axes() + grow,
            )
            .unwrap();
            let drift = e.support_drift(&to);
            let worst = dirs
                .iter()
                .map(|&n| (to.support(n) - e.support(n)).abs())
                .fold(0.0, f64::max);
            assert!(
                worst <= drift,
                "turn {angle}: moved {worst} > bound {drift}"
            );
        }
        let moved =
            Ellipsoid::new(e.center() + DVec3::X * 1e-3, e.orientation(), e.semi_axes()).unwrap();
        let drift = e.support_drift(&moved);
        assert!((drift - 2f64.sqrt() * 1e-3).abs() < 1e-15);
        assert!((moved.support(DVec3::X) - e.support(DVec3::X) - 1e-3).abs() < 1e-12);
        // A sphere's planes move with its centre alone, however it turns.
        let ball = Ellipsoid::sphere(e.center(), 1.0).unwrap();
        let turned = Ellipsoid::new(e.center() + DVec3::Y * 1e-3, e.orientation(), DVec3::ONE);
        let turned = turned.unwrap();
        assert!((ball.support_drift(&turned) - 1e-3).abs() < 1e-15);
        for &n in &dirs {
            assert!((turned.support(n) - ball.support(n)).abs() <= 1e-3 + 1e-15);
        }
        assert_eq!(e.support_drift(&e), 0.0, "no drift without a change");
    }

    #[test]
    fn aabb_is_tight() {
        let e = body();
        let b = e.aabb();
        // The box touches the surface: the support point along +x has x = max.x.
        assert!((e.support_point(DVec3::X).x - b.max.x).abs() < 1e-12);
        assert!((e.support_point(DVec3::NEG_Y).y - b.min.y).abs() < 1e-12);
    }

    #[test]
    fn mass_properties() {
        let e = Ellipsoid::new(DVec3::ZERO, DQuat::IDENTITY, DVec3::new(1.0, 2.0, 3.0)).unwrap();
        let v = 4.0 / 3.0 * std::f64::consts::PI * 6.0;
        assert!((e.volume() - v).abs() < 1e-12);
        let i = e.principal_inertia(2.0);
        assert!((i.x - 2.0 * v / 5.0 * 13.0).abs() < 1e-9);
        assert!((i.z - 2.0 * v / 5.0 * 5.0).abs() < 1e-9);
    }

    #[test]
    fn bad_inputs_are_named() {
        let err = Ellipsoid::new(DVec3::ZERO, DQuat::IDENTITY, DVec3::new(1.0, 0.0, 1.0));
        assert!(matches!(err, Err(ShapeError::SemiAxis { index: 1, .. })));
        let err = Ellipsoid::new(
            DVec3::ZERO,
            DQuat::from_xyzw(0.0, 0.0, 0.0, 0.0),
            DVec3::ONE,
        );
        assert!(matches!(err, Err(ShapeError::ZeroQuaternion(_))));
        let err = Ellipsoid::new(DVec3::new(f64::NAN, 0.0, 0.0), DQuat::IDENTITY, DVec3::ONE);
        assert!(matches!(
            err,
            Err(ShapeError::NonFinite {
                field: "center",
                ..
            })
        ));
        // Off-unit quaternions are normalised.
        let e = Ellipsoid::new(
            DVec3::ZERO,
            DQuat::from_xyzw(0.0, 0.0, 0.0, 1.0 + 1e-9),
            DVec3::ONE,
        );
        assert!((e.unwrap().orientation().length() - 1.0).abs() < 1e-15);
    }
}
