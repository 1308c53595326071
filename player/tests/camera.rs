//! Camera maths (no GPU).

use glam::{Vec3, Vec4Swizzles};
use octasplat_player::Camera;

#[test]
fn fitted_camera_sees_the_whole_box_inside_the_clip_volume() {
    let lo = Vec3::new(-3.0, 1.0, 10.0);
    let hi = Vec3::new(5.0, 2.0, 12.5);
    for aspect in [0.5, 1.0, 16.0 / 9.0] {
        for (dir, up) in [(Vec3::Z, Vec3::Y), (Vec3::new(1.0, -2.0, 0.3), Vec3::Z)] {
            let c = Camera::fit_from(lo, hi, aspect, dir, up);
            let vp = c.view_proj(aspect, lo, hi);
            for i in 0..8 {
                let p = Vec3::new(
                    if i & 1 == 0 { lo.x } else { hi.x },
                    if i & 2 == 0 { lo.y } else { hi.y },
                    if i & 4 == 0 { lo.z } else { hi.z },
                );
                let q = vp * p.extend(1.0);
                let n = q.xyz() / q.w;
                assert!(q.w > 0.0, "corner behind the eye");
                assert!(n.x.abs() <= 1.0 && n.y.abs() <= 1.0, "{aspect} {dir}: {n}");
                assert!(n.z > 0.0 && n.z < 1.0, "depth {}", n.z);
            }
        }
    }
}

#[test]
fn pixel_rays_project_back_to_their_pixel_centres() {
    let c = Camera {
        eye: Vec3::new(1.0, 2.0, 3.0),
        target: Vec3::new(-1.0, 0.5, -2.0),
        up: Vec3::Y,
        fov_y_deg: 55.0,
    };
    let (w, h) = (200u32, 120u32);
    let vp = c.view_proj(w as f32 / h as f32, Vec3::splat(-5.0), Vec3::splat(5.0));
    for (px, py) in [(0.0, 0.0), (199.0, 0.0), (57.0, 93.0), (100.0, 60.0)] {
        let (o, d) = c.pixel_ray(px, py, w, h);
        let q = vp * (o + d * 4.0).extend(1.0);
        let n = q.xyz() / q.w;
        // NDC y is up, pixel rows go down; pixel centres at +0.5.
        let sx = (n.x + 1.0) * 0.5 * w as f32 - 0.5;
        let sy = (1.0 - n.y) * 0.5 * h as f32 - 0.5;
        assert!(
            (sx - px).abs() < 1e-3 && (sy - py).abs() < 1e-3,
            "({px},{py}) -> ({sx},{sy})"
        );
    }
}

#[test]
fn orbit_zoom_pan_keep_their_invariants() {
    let mut c = Camera::fit(Vec3::splat(-1.0), Vec3::splat(1.0), 1.0);
    let d0 = (c.eye - c.target).length();
    c.orbit(0.7, 0.3);
    assert!(((c.eye - c.target).length() - d0).abs() < 1e-4 * d0);
    // Pitch clamps short of the pole instead of flipping over it.
    c.orbit(0.0, 10.0);
    let dir = (c.eye - c.target).normalize();
    assert!(dir.dot(Vec3::Y) < 1.0 && dir.dot(Vec3::Y) > 0.99);
    c.zoom(0.5);
    assert!(((c.eye - c.target).length() - 0.5 * d0).abs() < 1e-4 * d0);
    let before = c.eye - c.target;
    c.pan(0.1, -0.2);
    assert!((c.eye - c.target - before).length() < 1e-4);
}

#[test]
fn fit_up_puts_the_files_up_axis_up_on_screen() {
    use octasplat_format::UpAxis;
    let (lo, hi) = (Vec3::new(-1.0, -2.0, 0.0), Vec3::new(3.0, 1.0, 5.0));
    // Unknown and +Y are the plain fit.
    assert_eq!(
        Camera::fit_up(lo, hi, 1.5, UpAxis::Unknown),
        Camera::fit(lo, hi, 1.5)
    );
    assert_eq!(
        Camera::fit_up(lo, hi, 1.5, UpAxis::PosY),
        Camera::fit(lo, hi, 1.5)
    );
    for axis in [
        UpAxis::PosX,
        UpAxis::PosZ,
        UpAxis::NegX,
        UpAxis::NegY,
        UpAxis::NegZ,
    ] {
        let c = Camera::fit_up(lo, hi, 1.5, axis);
        let up = Vec3::from(axis.vector().unwrap());
        assert_eq!(c.up, up, "{axis:?}");
        // A side view: the view direction is perpendicular to up, and the
        // box centre is looked at.
        let f = (c.target - c.eye).normalize();
        assert!(f.dot(up).abs() < 1e-6, "{axis:?}");
        assert!((c.target - (lo + hi) * 0.5).length() < 1e-6);
        // Up on screen: the view matrix maps up to +y.
        let v = c.view().transform_vector3(up);
        assert!((v - Vec3::Y).length() < 1e-5, "{axis:?}: {v}");
    }
}

#[test]
fn home_is_oblique_from_above_and_top_looks_down_the_up_axis() {
    use octasplat_format::UpAxis;
    use octasplat_player::camera::{HOME_ELEVATION_DEG, fit_check};
    let (lo, hi) = (Vec3::new(-1.0, -2.0, 0.0), Vec3::new(3.0, 1.0, 5.0));
    let centre = (lo + hi) * 0.5;
    for axis in [UpAxis::PosZ, UpAxis::PosY, UpAxis::NegX, UpAxis::Unknown] {
        let up = axis.vector().map_or(Vec3::Y, Vec3::from);
        for aspect in [0.75, 16.0 / 9.0] {
            let h = Camera::home(lo, hi, aspect, axis);
            assert!((h.target - centre).length() < 1e-5);
            // The eye is HOME_ELEVATION_DEG above the horizon, up is up on screen.
            let d = (h.eye - h.target).normalize();
            let elevation = d.dot(up).asin().to_degrees();
            assert!(
                (elevation - HOME_ELEVATION_DEG).abs() < 1e-3,
                "{axis:?}: {elevation}"
            );
            let v = h.view().transform_vector3(up);
            assert!(v.y > 0.8 && v.x.abs() < 1e-4, "{axis:?}: {v}");
            // Not a side view along an axis: oblique in azimuth too.
            let side = Camera::fit_up(lo, hi, aspect, axis);
            let s = (side.eye - side.target).normalize();
            let flat = (d - up * d.dot(up)).normalize();
            assert!(flat.dot(s) < 0.9, "{axis:?}: azimuth equals the side view");
            assert!(
                fit_check(&h, lo, hi, aspect),
                "{axis:?}: sphere not in view"
            );
            let t = Camera::top(lo, hi, aspect, axis);
            let down = (t.target - t.eye).normalize();
            assert!(
                (down + up).length() < 1e-5,
                "{axis:?}: top looks along {down}"
            );
            assert!(fit_check(&t, lo, hi, aspect));
        }
    }
}
