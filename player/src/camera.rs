//! A right-handed look-at camera in the file's local frame.

use glam::{Mat4, Vec3};

/// Right-handed look-at camera; coordinates are in the file's local frame
/// (the frame of [`octasplat_format::SplatFile::bounds`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position.
    pub eye: Vec3,
    /// Point looked at.
    pub target: Vec3,
    /// Up direction (need not be orthogonal to the view direction).
    pub up: Vec3,
    /// Vertical field of view in degrees.
    pub fov_y_deg: f32,
}

/// Default vertical field of view of fitted cameras, degrees.
pub const DEFAULT_FOV_Y_DEG: f32 = 40.0;
/// Elevation of the [`Camera::home`] view above the horizon, degrees.
pub const HOME_ELEVATION_DEG: f32 = 30.0;
/// Azimuth of the [`Camera::home`] view from the side view, degrees.
pub const HOME_AZIMUTH_DEG: f32 = -35.0;

impl Camera {
    /// A camera looking at the centre of the box from +Z with +Y up, far
    /// enough that the box's bounding sphere fits the view at this aspect
    /// (width / height).
    pub fn fit(bounds_min: Vec3, bounds_max: Vec3, aspect: f32) -> Camera {
        Self::fit_from(bounds_min, bounds_max, aspect, Vec3::Z, Vec3::Y)
    }

    /// Like [`Camera::fit`], with `up` the file's up axis: a side view with
    /// the up axis vertical on screen and +X to the right where possible
    /// (z-up: from −Y; x-up: from −Z; y-up or unknown: from +Z, which is
    /// [`Camera::fit`]); a negative up axis mirrors that view.
    pub fn fit_up(
        bounds_min: Vec3,
        bounds_max: Vec3,
        aspect: f32,
        up: octasplat_format::UpAxis,
    ) -> Camera {
        let (dir, up) = Self::side_and_up(up);
        Self::fit_from(bounds_min, bounds_max, aspect, dir, up)
    }

    /// The side direction (eye side) and screen-up of [`Camera::fit_up`].
    fn side_and_up(up: octasplat_format::UpAxis) -> (Vec3, Vec3) {
        use octasplat_format::UpAxis as U;
        match up {
            U::Unknown | U::PosY => (Vec3::Z, Vec3::Y),
            U::NegY => (-Vec3::Z, -Vec3::Y),
            U::PosZ => (-Vec3::Y, Vec3::Z),
            U::NegZ => (Vec3::Y, -Vec3::Z),
            U::PosX => (-Vec3::Z, Vec3::X),
            U::NegX => (Vec3::Z, -Vec3::X),
        }
    }

    /// The base that `--eye` or `--target` amend (the default view with
    /// neither is [`Camera::fit_box`]): the bounding sphere fills the view, seen from
    /// [`HOME_ELEVATION_DEG`] above the horizon of the file's up axis and
    /// [`HOME_AZIMUTH_DEG`] round from the [`Camera::fit_up`] side view.
    pub fn home(
        bounds_min: Vec3,
        bounds_max: Vec3,
        aspect: f32,
        up: octasplat_format::UpAxis,
    ) -> Camera {
        let (dir, up) = Self::home_direction(up);
        Self::fit_from(bounds_min, bounds_max, aspect, dir, up)
    }

    /// The direction of the [`Camera::home`] view (eye side, not normalised)
    /// and its screen-up.
    fn home_direction(up: octasplat_format::UpAxis) -> (Vec3, Vec3) {
        let (side, up) = Self::side_and_up(up);
        let right = up.cross(side);
        let (el, az) = (
            HOME_ELEVATION_DEG.to_radians(),
            HOME_AZIMUTH_DEG.to_radians(),
        );
        let dir = (side * az.cos() + right * az.sin()) * el.cos() + up * el.sin();
        (dir, up)
    }

    /// The default view (`octaplay` with no `--eye`/`--target`, and the web
    /// player's `fitBox`): from the [`Camera::home`] direction, the nearest
    /// eye at which all 8 corners of the box project within 98% of the frame
    /// at this aspect and vertical field of view (degrees), so the projected
    /// box fills the frame along its tighter axis, shifted in the view plane
    /// so the projected box is centred. The rounds of centring run in f64, as
    /// the web's do in JavaScript numbers; a test keeps the two equal.
    pub fn fit_box(
        bounds_min: Vec3,
        bounds_max: Vec3,
        aspect: f32,
        up: octasplat_format::UpAxis,
        fov_y_deg: f32,
    ) -> Camera {
        let (dir, upv) = Self::home_direction(up);
        Self::fit_box_from(bounds_min, bounds_max, aspect, dir, upv, fov_y_deg)
    }

    /// Like [`Camera::fit_box`], looking along `-dir` (the eye on the `dir`
    /// side, `upv` up on screen, not parallel to `dir`): the web player's
    /// `fitBoxFrom`.
    pub fn fit_box_from(
        bounds_min: Vec3,
        bounds_max: Vec3,
        aspect: f32,
        dir: Vec3,
        upv: Vec3,
        fov_y_deg: f32,
    ) -> Camera {
        use glam::DVec3;
        let dir = dir.normalize();
        let right = (-dir).cross(upv).normalize();
        let u = right.cross(-dir);
        let (dir, right, u) = (dir.as_dvec3(), right.as_dvec3(), u.as_dvec3());
        let ty = (f64::from(fov_y_deg) * std::f64::consts::PI / 360.0).tan();
        let tx = ty * f64::from(aspect);
        let (lo, hi) = (bounds_min.as_dvec3(), bounds_max.as_dvec3());
        let centre = (lo + hi) / 2.0;
        let rel: Vec<[f64; 3]> = (0..8)
            .map(|k| {
                let p = DVec3::new(
                    if k & 1 != 0 { hi.x } else { lo.x },
                    if k & 2 != 0 { hi.y } else { lo.y },
                    if k & 4 != 0 { hi.z } else { lo.z },
                );
                let d = p - centre;
                [d.dot(right), d.dot(u), d.dot(dir)]
            })
            .collect();
        // The eye on the home direction, shifted in the view plane by (sx, sy)
        // and at distance `dist` from the box centre's plane: every corner
        // within 98% of the frame, the tighter axis touched, the projected box
        // centred (a fixed point, reached in a few rounds).
        let m = 0.98;
        let (mut sx, mut sy, mut dist) = (0.0f64, 0.0f64, 1e-6f64);
        for _ in 0..32 {
            dist = 1e-6;
            for &[x, y, z] in &rel {
                dist = dist
                    .max(z + (x - sx).abs() / (tx * m))
                    .max(z + (y - sy).abs() / (ty * m));
            }
            let (mut xmin, mut xmax) = (f64::INFINITY, f64::NEG_INFINITY);
            let (mut ymin, mut ymax) = (f64::INFINITY, f64::NEG_INFINITY);
            for &[x, y, z] in &rel {
                let depth = dist - z;
                xmin = xmin.min((x - sx) / depth);
                xmax = xmax.max((x - sx) / depth);
                ymin = ymin.min((y - sy) / depth);
                ymax = ymax.max((y - sy) / depth);
            }
            sx += (xmin + xmax) / 2.0 * dist;
            sy += (ymin + ymax) / 2.0 * dist;
        }
        let target = centre + right * sx + u * sy;
        let target = target.as_vec3();
        Camera {
            eye: (target.as_dvec3() + dir * dist).as_vec3(),
            target,
            up: upv,
            fov_y_deg,
        }
    }

    /// The view from a scanner (`--view scanner`, the web's `view=scanner`):
    /// the eye at the scanner's `position` (local frame), looking at the
    /// centre of the box, with the file's up axis up; where the file's up axis
    /// is unknown (PCD), the sensor's −y axis (`rotation`, `[w, x, y, z]`, turned
    /// into the local frame) is up, PCL's camera convention (x right, y down,
    /// z forward), so a depth camera's cloud is upright as the sensor saw it.
    ///
    /// One rule for both kinds of scan: a depth camera (PCD) looks at what it
    /// recorded, so the box centre lies ahead of it, along its +z; a terrestrial
    /// station (E57) stands inside its scan, whose own z axis is up (looking
    /// along it would show the ceiling), and the box centre is a direction that
    /// holds part of the scan. Where the eye is at the centre (within 0.1% of the
    /// box diagonal) or the centre lies straight along the up direction, the view
    /// looks along the home view's direction ([`Camera::home`]) instead.
    /// Computed in f64 from the f32 bounds and home direction, rounded once, as
    /// the web's `scannerView` does; a test keeps the two equal.
    pub fn scanner(
        bounds_min: Vec3,
        bounds_max: Vec3,
        up_axis: octasplat_format::UpAxis,
        position: Vec3,
        rotation: [f64; 4],
        fov_y_deg: f32,
    ) -> Camera {
        use glam::DVec3;
        let (lo, hi) = (bounds_min.as_dvec3(), bounds_max.as_dvec3());
        let centre = (lo + hi) / 2.0;
        let radius = ((hi - lo).length() / 2.0).max(1e-6);
        let eye = position.as_dvec3();
        let up = if up_axis == octasplat_format::UpAxis::Unknown {
            // −(R · ŷ): minus the second column of the rotation matrix.
            let [w, x, y, z] = rotation;
            DVec3::new(
                -2.0 * (x * y - w * z),
                -(1.0 - 2.0 * (x * x + z * z)),
                -2.0 * (y * z + w * x),
            )
        } else {
            Self::side_and_up(up_axis).1.as_dvec3()
        };
        let to_centre = centre - eye;
        let dist = to_centre.length();
        let target = if dist < 2e-3 * radius || to_centre.cross(up).length() < 1e-6 * dist {
            let dir = Self::home_direction(up_axis).0.as_dvec3();
            eye - dir / dir.length() * radius
        } else {
            centre
        };
        Camera {
            eye: position,
            target: target.as_vec3(),
            up: up.as_vec3(),
            fov_y_deg,
        }
    }

    /// The T key: looking straight down the file's up axis, the far side of
    /// the [`Camera::fit_up`] view at the top of the screen (z-up: north up),
    /// the projected box filling the frame as in [`Camera::fit_box`] (the
    /// web player's `top`).
    pub fn top(
        bounds_min: Vec3,
        bounds_max: Vec3,
        aspect: f32,
        up: octasplat_format::UpAxis,
    ) -> Camera {
        let (side, up) = Self::side_and_up(up);
        Self::fit_box_from(bounds_min, bounds_max, aspect, up, -side, DEFAULT_FOV_Y_DEG)
    }

    /// Like [`Camera::fit`], looking along `-dir` (the eye sits on the `dir` side).
    pub fn fit_from(
        bounds_min: Vec3,
        bounds_max: Vec3,
        aspect: f32,
        dir: Vec3,
        up: Vec3,
    ) -> Camera {
        let centre = (bounds_min + bounds_max) * 0.5;
        let radius = ((bounds_max - bounds_min).length() * 0.5).max(1e-6);
        let fov_y = DEFAULT_FOV_Y_DEG.to_radians();
        let half_x = ((fov_y * 0.5).tan() * aspect.max(1e-3)).atan();
        let half = (fov_y * 0.5).min(half_x);
        let dist = radius / half.sin();
        let dir = dir.try_normalize().unwrap_or(Vec3::Z);
        Camera {
            eye: centre + dir * dist,
            target: centre,
            up,
            fov_y_deg: DEFAULT_FOV_Y_DEG,
        }
    }

    /// World-to-view matrix.
    pub fn view(&self) -> Mat4 {
        glam::camera::rh::view::look_at_mat4(self.eye, self.target, self.up)
    }

    /// Near and far planes enclosing the sphere around the box, from this eye.
    pub fn clip_planes(&self, bounds_min: Vec3, bounds_max: Vec3) -> (f32, f32) {
        let centre = (bounds_min + bounds_max) * 0.5;
        let radius = ((bounds_max - bounds_min).length() * 0.5).max(1e-6);
        let d = (centre - self.eye).length();
        let far = (d + radius) * 1.01;
        let near = (d - radius).max(far * 1e-4) * 0.99;
        (near, far)
    }

    /// View-projection matrix (wgpu clip space, depth 0..1) for a scene within the box.
    pub fn view_proj(&self, aspect: f32, bounds_min: Vec3, bounds_max: Vec3) -> Mat4 {
        let (near, far) = self.clip_planes(bounds_min, bounds_max);
        // wgpu clip space: right-handed view, NDC y up, depth 0..1 (the DirectX convention).
        glam::camera::rh::proj::directx::perspective(self.fov_y_deg.to_radians(), aspect, near, far)
            * self.view()
    }

    /// The ray through the centre of pixel (`px`, `py`) of a `width` × `height`
    /// image (pixel (0,0) is the top left): origin and unit direction.
    pub fn pixel_ray(&self, px: f32, py: f32, width: u32, height: u32) -> (Vec3, Vec3) {
        let forward = (self.target - self.eye).normalize();
        let right = forward.cross(self.up).normalize();
        let up = right.cross(forward);
        let t = (self.fov_y_deg.to_radians() * 0.5).tan();
        let aspect = width as f32 / height as f32;
        let x = ((px + 0.5) / width as f32 * 2.0 - 1.0) * t * aspect;
        let y = (1.0 - (py + 0.5) / height as f32 * 2.0) * t;
        (self.eye, (forward + right * x + up * y).normalize())
    }

    /// Orbit the eye about the target: `yaw` about `up`, `pitch` about the
    /// camera's right axis (radians); pitch stops short of the poles.
    pub fn orbit(&mut self, yaw: f32, pitch: f32) {
        let up = self.up.normalize();
        let offset = self.eye - self.target;
        let yawed = glam::Quat::from_axis_angle(up, -yaw) * offset;
        let right = yawed.cross(up).try_normalize().unwrap_or(Vec3::X);
        let current = (yawed.normalize().dot(up)).clamp(-1.0, 1.0).acos();
        let limit = 0.01;
        let new = (current - pitch).clamp(limit, std::f32::consts::PI - limit);
        let pitched = glam::Quat::from_axis_angle(right, current - new) * yawed;
        self.eye = self.target + pitched;
    }

    /// Move the eye towards the target by `factor` (< 1 zooms in).
    pub fn zoom(&mut self, factor: f32) {
        self.eye = self.target + (self.eye - self.target) * factor;
    }

    /// Pan eye and target in the view plane by fractions of the view height.
    pub fn pan(&mut self, dx: f32, dy: f32) {
        let forward = self.target - self.eye;
        let dist = forward.length();
        let f = forward / dist;
        let right = f.cross(self.up).normalize();
        let up = right.cross(f);
        let scale = 2.0 * dist * (self.fov_y_deg.to_radians() * 0.5).tan();
        let delta = (-right * dx + up * dy) * scale;
        self.eye += delta;
        self.target += delta;
    }
}

/// Whether the bounding sphere of the box lies within the view of `camera`
/// at `aspect` and touches its edge (it fills the view), within 1%.
pub fn fit_check(camera: &Camera, bounds_min: Vec3, bounds_max: Vec3, aspect: f32) -> bool {
    let centre = (bounds_min + bounds_max) * 0.5;
    let radius = (bounds_max - bounds_min).length() * 0.5;
    let d = (centre - camera.eye).length();
    let angular = (radius / d).asin();
    let half_y = (camera.fov_y_deg.to_radians() * 0.5).min(std::f32::consts::FRAC_PI_2);
    let half_x = ((half_y.tan()) * aspect).atan();
    let half = half_y.min(half_x);
    angular <= half * 1.01 && angular >= half * 0.99
}

/// A scanner position the file records (its metadata's `scanners`: E57
/// poses, PCD `VIEWPOINT`s, written by the bake), WORLD coordinates.
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
pub struct Scanner {
    /// The input file it came from.
    pub source: String,
    /// The scanner's position.
    pub position: [f64; 3],
    /// The scanner's orientation, a unit quaternion `[w, x, y, z]` (scanner axes to world).
    pub rotation: [f64; 4],
}

/// The scanners in a file's metadata JSON (`scanners`; none when it has no
/// such list). A list that is not an array of finite poses is an error (its
/// text), so a damaged record is never silently a view.
pub fn scanners_of(metadata: &str) -> Result<Vec<Scanner>, String> {
    #[derive(serde::Deserialize)]
    struct Meta {
        #[serde(default)]
        scanners: Option<serde_json::Value>,
    }
    let Ok(Meta {
        scanners: Some(list),
    }) = serde_json::from_str::<Meta>(metadata)
    else {
        return Ok(Vec::new());
    };
    let list: Vec<Scanner> = serde_json::from_value(list)
        .map_err(|e| format!("the metadata's \"scanners\" is not a list of poses: {e}"))?;
    for (i, s) in list.iter().enumerate() {
        let finite = s.position.iter().chain(&s.rotation).all(|v| v.is_finite());
        let norm = s.rotation.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !finite || (norm - 1.0).abs() > 1e-6 {
            return Err(format!(
                "the metadata's scanner {i} ({}) has a non-finite position or a rotation that \
                 is not a unit quaternion",
                s.source
            ));
        }
    }
    Ok(list)
}

/// A camera given on the command line: eye and target in WORLD coordinates
/// (the file's origin + local, f64), up and field of view; what is not given
/// comes from [`Camera::fit_box`] (neither eye nor target given) or
/// [`Camera::home`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CameraSpec {
    /// Eye, world coordinates.
    pub eye: Option<[f64; 3]>,
    /// Point looked at, world coordinates.
    pub target: Option<[f64; 3]>,
    /// Up direction.
    pub up: Option<[f64; 3]>,
    /// Vertical field of view, degrees.
    pub fov_y_deg: Option<f32>,
    /// `--view scanner:N`: the view from the file's N-th scanner (0-based,
    /// [`Camera::scanner`]) instead of the default view.
    pub scanner: Option<usize>,
}

impl CameraSpec {
    /// Whether nothing is given (the [`Camera::fit_box`] default view).
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }

    /// The camera in the local frame of `file` (its bounds, origin, up axis
    /// and scanners) at `aspect`: world minus origin in f64, rounded once to f32.
    pub fn resolve(
        &self,
        file: &crate::lod::FileIndex,
        aspect: f32,
    ) -> Result<Camera, crate::PlayerError> {
        let (bounds, origin, up_axis) = (file.bounds, file.origin, file.up_axis);
        let local = |w: [f64; 3]| {
            Vec3::new(
                (w[0] - origin[0]) as f32,
                (w[1] - origin[1]) as f32,
                (w[2] - origin[2]) as f32,
            )
        };
        // As the web player's initial camera: with neither eye nor target the
        // projected box fills the frame (at the given field of view); either
        // one amends the sphere-framed home view.
        let mut c = if let Some(n) = self.scanner {
            let scanners = file
                .scanners
                .as_ref()
                .map_err(|e| crate::OptionError::Scanner {
                    file: file.name.clone(),
                    reason: e.clone(),
                })?;
            let s = scanners.get(n).ok_or_else(|| crate::OptionError::Scanner {
                file: file.name.clone(),
                reason: match scanners.len() {
                    0 => "it records no scanner position (E57 pose or PCD VIEWPOINT)".into(),
                    1 => "it records 1 scanner position (scanner:0)".into(),
                    k => format!(
                        "it records {k} scanner positions (scanner:0 .. scanner:{})",
                        k - 1
                    ),
                },
            })?;
            let fov = self.fov_y_deg.unwrap_or(DEFAULT_FOV_Y_DEG);
            Camera::scanner(
                bounds.0,
                bounds.1,
                up_axis,
                local(s.position),
                s.rotation,
                fov,
            )
        } else if self.eye.is_none() && self.target.is_none() {
            // (A --fov outside 0..180 is refused below.)
            let fov = self.fov_y_deg.unwrap_or(DEFAULT_FOV_Y_DEG);
            Camera::fit_box(bounds.0, bounds.1, aspect, up_axis, fov)
        } else {
            Camera::home(bounds.0, bounds.1, aspect, up_axis)
        };
        if let Some(e) = self.eye {
            c.eye = local(e);
        }
        if let Some(t) = self.target {
            c.target = local(t);
        }
        if let Some(u) = self.up {
            c.up = u.map(|v| v as f32).into();
        }
        if let Some(f) = self.fov_y_deg {
            if !(f > 0.0 && f < 180.0) {
                return Err(crate::OptionError::Fov(f).into());
            }
            c.fov_y_deg = f;
        }
        let dir = c.target - c.eye;
        if dir.length() < 1e-12 || dir.cross(c.up).length() < 1e-12 * dir.length() {
            return Err(crate::OptionError::DegenerateCamera.into());
        }
        Ok(c)
    }
}
