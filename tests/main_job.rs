//! The README's main job, as a new user runs it: bake the embedded bunny and
//! show it; without a display it writes a PNG and prints its path.

use octasplat_format::{SplatFile, mmap::MappedFile};
use std::process::Command;

#[test]
fn main_job_bakes_the_embedded_bunny_and_renders_a_png() {
    if std::env::var("OCTASPLAT_SKIP_GPU_TESTS").is_ok_and(|v| v == "1") {
        println!("SKIPPED GPU test main_job: OCTASPLAT_SKIP_GPU_TESTS=1");
        return;
    }
    let (dir, osplat) = octasplat_testkit::temp_path("bunny.osplat");
    let png = dir.path().join("bunny.png");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_octasplat"));
    cmd.args(["--headless", "--output"])
        .arg(&osplat)
        .arg("--png")
        .arg(&png);
    let out = octasplat_testkit::output_of(octasplat_testkit::on_cpu_adapter(&mut cmd, None));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "main job failed: {stderr}");
    // It prints the PNG's path on stdout.
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(stdout.trim(), png.display().to_string());
    // The summary names the input and the counts.
    assert!(stderr.contains("34834 read"), "summary: {stderr}");

    let map = MappedFile::open(&osplat).unwrap();
    let file = SplatFile::parse(map.bytes()).unwrap();
    file.verify().unwrap();
    // Level 0 holds one splat per input point; coarser levels add about a quarter.
    let levels = file.levels();
    assert_eq!(levels[0].splats, 34_834);
    assert!(levels.len() >= 2, "a coarse level: {levels:?}");
    assert!(file.splat_count() < 34_834 * 3 / 2);

    // The picture shows a bunny-sized object: a good part of the frame is not background.
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&png).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let px = info.color_type.samples();
    let data = &buf[..info.buffer_size()];
    let bg = &data[..3];
    let object = data.chunks_exact(px).filter(|p| &p[..3] != bg).count();
    let frac = object as f64 / (info.width * info.height) as f64;
    assert!(
        (0.10..0.70).contains(&frac),
        "object covers {:.1}% of the image",
        frac * 100.0
    );
}

#[test]
fn main_job_reports_a_missing_input_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_octasplat"))
        .args(["--headless", "--input"])
        .arg(dir.path().join("nope.ply"))
        .arg("--output")
        .arg(dir.path().join("x.osplat"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("nope.ply"), "{stderr}");
    assert!(!dir.path().join("x.osplat").exists());
}
