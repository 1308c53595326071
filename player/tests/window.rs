//! Window mode under a real X server (Xvfb): the window opens, draws the
//! model fitted to the view, and the screenshot it saves shows it.
//!
//! Needs `Xvfb` (Debian: `xvfb`); CI installs it. Without it the test fails
//! with a message, unless OCTASPLAT_SKIP_WINDOW_TESTS=1 is set explicitly.

use octasplat_testkit as common;

use common::*;

use octasplat_player::Image;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

struct Xvfb(Child);

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Start Xvfb on a free display number; returns the server and `:N`.
fn start_xvfb() -> (Xvfb, String) {
    for n in 0..50u32 {
        let num = 140 + (std::process::id() % 200) + n;
        if std::path::Path::new(&format!("/tmp/.X11-unix/X{num}")).exists() {
            continue;
        }
        let child = Command::new("Xvfb")
            .args([format!(":{num}").as_str(), "-screen", "0", "640x480x24", "-nolisten", "tcp"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap_or_else(|e| {
                panic!("cannot start Xvfb ({e}): install it (Debian: apt-get install xvfb) or set OCTASPLAT_SKIP_WINDOW_TESTS=1")
            });
        let server = Xvfb(child);
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(10) {
            if std::path::Path::new(&format!("/tmp/.X11-unix/X{num}")).exists() {
                return (server, format!(":{num}"));
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
    panic!("Xvfb did not come up on any display");
}

#[test]
fn window_mode_draws_the_model_and_saves_a_screenshot() {
    if std::env::var("OCTASPLAT_SKIP_WINDOW_TESTS").is_ok_and(|v| v == "1")
        || std::env::var("OCTASPLAT_SKIP_GPU_TESTS").is_ok_and(|v| v == "1")
    {
        println!("SKIPPED window test: skip switch set");
        return;
    }
    let (dir, file) = octasplat_testkit::temp_sphere("sphere.osplat", 5_000, Colour::None, 1024);
    let shot = dir.path().join("shot.png");
    let (_x, display) = start_xvfb();
    // The viewer with EXTRA options, on the CPU adapter: a screenshot after 3 frames.
    let run = |extra: &[&str], shot: &std::path::Path| {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_octaplay"));
        cmd.arg(&file)
            .args(extra)
            .args(["--screenshot-after-frames", "3"])
            .arg(shot);
        output_of(on_cpu_adapter(&mut cmd, Some(&display)))
    };
    let out = run(&[], &shot);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "octaplay window mode failed: {err}");
    // The keys are printed once at start.
    assert_eq!(err.matches("keys:").count(), 1, "{err}");
    assert!(
        err.contains("T top view") && err.contains("C cycle colour"),
        "{err}"
    );
    let img = Image::load_png(&shot).unwrap();
    // The sphere fitted to the view covers the centre of the window and leaves the corners as background.
    let bg = img.pixel(0, 0);
    let centre = img.pixel(img.width / 2, img.height / 2);
    assert_ne!(centre[..3], bg[..3], "nothing drawn at the window's centre");
    let object = img.pixels().filter(|(_, _, p)| p[..3] != bg[..3]).count();
    let frac = object as f64 / (img.width * img.height) as f64;
    assert!(
        (0.05..0.8).contains(&frac),
        "sphere covers {:.1}% of the window",
        frac * 100.0
    );
    // The same viewer with `--level 0`: the whole finest cut, coloured by --color.
    let level_shot = dir.path().join("level.png");
    let out = run(&["--level", "0", "--color", "normal"], &level_shot);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "octaplay --level 0 window mode failed: {err}"
    );
    assert!(err.contains("level 0 whole"), "{err}");
    let level = Image::load_png(&level_shot).unwrap();
    let bg = level.pixel(0, 0);
    let drawn: Vec<[u8; 4]> = level
        .pixels()
        .map(|(_, _, p)| p)
        .filter(|p| p[..3] != bg[..3])
        .collect();
    assert!(drawn.len() as f64 > 0.05 * f64::from(level.width * level.height));
    // `normal` colours by direction: not the grey of the default (`none`) image.
    let coloured = drawn
        .iter()
        .filter(|p| p[..3].iter().max().unwrap() - p[..3].iter().min().unwrap() > 60)
        .count();
    assert!(
        coloured * 4 > drawn.len(),
        "{coloured} of {} coloured",
        drawn.len()
    );
    // A --vram too small for the cut: an error naming the figures, no screenshot.
    let small_shot = dir.path().join("small.png");
    let out = run(&["--level", "0", "--vram", "64K"], &small_shot);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("sphere.osplat") && err.contains("level 0 is") && err.contains("--vram"),
        "{err}"
    );
    assert!(!small_shot.exists());
}
