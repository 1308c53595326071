//! The tiled bake against the in-core one, per point; its determinism, resume and
//! refusals. "In-core" is the same bake with enough memory for one tile; "tiled"
//! forces dozens of tiles with a tiny `--memory`.

use octasplat_bake::io::PointCloud;
use octasplat_bake::{BakeOptions, Baked, bake_cloud, bake_files, tiled};
use octasplat_testkit::bake_args;
use octasplat_testkit::synth::{Sampling, Surface, sample};
use std::path::{Path, PathBuf};
use std::process::Command;

const BIG: u64 = 8 << 30;
const TINY: u64 = 1 << 20;

fn opts(memory: u64) -> BakeOptions {
    BakeOptions {
        run: octasplat_bake::RunOptions {
            quiet: true,
            memory: octasplat_bake::MemoryBudget::new(memory).unwrap(),
            ..Default::default()
        },
        ..Default::default()
    }
}

fn angle_deg(a: [f32; 3], b: [f32; 3]) -> f64 {
    let d: f64 = (0..3).map(|i| f64::from(a[i]) * f64::from(b[i])).sum();
    d.clamp(-1.0, 1.0).acos().to_degrees()
}

/// Compare the level-0 splats of two bakes of the same cloud, point by point (matched
/// by centre). Returns (fraction within 0.1°, flipped count, points); a point with a
/// splat in one bake only counts as not within.
fn compare(name: &str, a: &Baked, b: &Baked) -> (f64, usize, usize) {
    let key = |c: [f32; 3]| c.map(f32::to_bits);
    let index: std::collections::HashMap<[u32; 3], usize> = b
        .splats
        .iter()
        .enumerate()
        .map(|(i, s)| (key(s.centre), i))
        .collect();
    let mut within = 0;
    let mut flipped = 0;
    let mut unmatched = 0;
    let mut worst = 0f64;
    for s in &a.splats {
        let Some(&j) = index.get(&key(s.centre)) else {
            unmatched += 1;
            continue;
        };
        let ang = angle_deg(s.normals[0], b.splats[j].normals[0]);
        worst = worst.max(ang);
        if ang <= 0.1 {
            within += 1;
        }
        if ang > 90.0 {
            flipped += 1;
        }
    }
    let n = a.splats.len().max(b.splats.len());
    let f = within as f64 / n as f64;
    println!(
        "{name}: {} / {} splats, {unmatched} unmatched, {:.4} % within 0.1°, {flipped} flipped, worst {worst:.3}°",
        a.splats.len(),
        b.splats.len(),
        100.0 * f
    );
    (f, flipped, n)
}

fn tiles_of(cloud: &PointCloud, memory: u64) -> usize {
    let dir = tempfile::tempdir().unwrap();
    let (m, _) = tiled::plan(
        tiled::Source::Memory(cloud),
        dir.path(),
        &opts(memory),
        &|_, _| {},
    )
    .unwrap();
    m.tiles.len()
}

fn torus(n: usize, seed: u64, noise: f64) -> PointCloud {
    sample(
        Surface::Torus {
            major: 1.0,
            minor: 0.35,
        },
        Sampling {
            n,
            density_ratio: 4.0,
            noise,
            seed,
        },
    )
    .cloud
}

/// Three overlapping noisy "scans" of a torus, slightly misregistered, merged: the
/// layered, uneven overlaps of a raw merged range scan.
fn merged_scans() -> PointCloud {
    let mut out = PointCloud::default();
    for (i, off) in [
        [0.0, 0.0, 0.0],
        [0.002, -0.001, 0.001],
        [-0.001, 0.002, -0.002],
    ]
    .iter()
    .enumerate()
    {
        let c = torus(20_000, 11 + i as u64, 0.3);
        out.positions.extend(
            c.positions
                .iter()
                .map(|p| [p[0] + off[0], p[1] + off[1], p[2] + off[2]]),
        );
    }
    out
}

fn bunny() -> PointCloud {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/bunny.ply");
    octasplat_bake::io::read(&p, None, &|_, _| {}).unwrap()
}

#[test]
fn tiled_equals_in_core_per_point() {
    for (name, cloud) in [
        ("torus", torus(60_000, 5, 0.0)),
        ("bunny", bunny()),
        ("merged scans", merged_scans()),
    ] {
        let tiles = tiles_of(&cloud, TINY);
        assert!(tiles >= 8, "{name}: only {tiles} tiles");
        assert_eq!(tiles_of(&cloud, BIG), 1);
        let a = bake_cloud(&cloud, &opts(BIG)).unwrap();
        let b = bake_cloud(&cloud, &opts(TINY)).unwrap();
        println!("{name}: {tiles} tiles");
        let (f, flipped, _) = compare(name, &a, &b);
        assert!(f >= 0.999, "{name}: {:.4} % within 0.1°", 100.0 * f);
        assert_eq!(
            flipped, 0,
            "{name}: splats flipped against the in-core bake"
        );
        assert_eq!(
            a.summary.components, b.summary.components,
            "{name}: components"
        );
        // The merge reads the votes owner tile by owner tile: it holds a small share.
        let (peak, votes) = (
            b.summary.merge_votes_peak.unwrap(),
            b.summary.merge_votes.unwrap(),
        );
        println!("{name}: {votes} votes, at most {peak} at once");
        assert!(votes > 0 && peak * 4 <= votes, "{name}: {peak} of {votes}");
    }
}

/// A torus with a dense cluster (30 k points in a cube of 10^-4, far below the old
/// histogram's 2^-9 cells) and 6 000 copies of one point: the plan cuts the cluster
/// into tiles within capacity; the copies, one key of the Morton grid, stay one tile
/// over capacity, which the manifest names, and the bake merges them.
#[test]
fn a_dense_cluster_is_planned_within_capacity_and_coincident_points_are_named() {
    let mut cloud = torus(20_000, 6, 0.1);
    let mut rng = octasplat_testkit::synth::Rng::new(1);
    cloud
        .positions
        .extend((0..30_000).map(|_| [0, 1, 2].map(|_| 1e-4 * rng.uniform())));
    cloud
        .positions
        .extend(std::iter::repeat_n([0.05, 0.0, 0.0], 6_000));
    let dir = tempfile::tempdir().unwrap();
    let (m, _) = tiled::plan(
        tiled::Source::Memory(&cloud),
        dir.path(),
        &opts(TINY),
        &|_, _| {},
    )
    .unwrap();
    let over = m.over_capacity();
    println!(
        "{} tiles of at most {}; over: {:?}",
        m.tiles.len(),
        m.tile_capacity,
        over.iter().map(|&i| &m.tiles[i]).collect::<Vec<_>>()
    );
    assert_eq!(over.len(), 1, "the copies only");
    let t = &m.tiles[over[0]];
    assert_eq!((t.depth, t.points), (tiled::FINEST_DEPTH, 6_000));
    let note = m.over_capacity_note().unwrap();
    assert!(note.contains("6000") && note.contains("2^-21"), "{note}");
    // The cluster's cell (2^-9 of the box) was cut: tiles below depth 9 hold it.
    assert!(m.tiles.iter().any(|t| t.depth > 9 && t.points > 1_000));
    let baked = bake_cloud(&cloud, &opts(TINY)).unwrap();
    assert!(baked.summary.points.duplicates_merged >= 5_999);
}

/// A manifest with a tile above capacity coarser than one Morton key was written by
/// the planner before the refined histogram (which left 2^-9 cells whole): refused.
#[test]
fn an_old_plans_over_capacity_tile_is_refused() {
    let (_dir, _input, work) = planned_small_torus();
    // Written through the library, so its checksum is right: only the plan is old.
    let wd = octasplat_bake::tiled::WorkDir::new(&work);
    let mut m = wd.load().unwrap();
    assert_eq!(m.tiles.len(), 1);
    m.memory = 4 << 20;
    m.tile_capacity = octasplat_bake::MemoryBudget::capacity_of(m.memory);
    m.merge_level = octasplat_bake::tiled::merge_level(m.points, m.tile_capacity);
    m.tiles[0].depth = 9;
    m.tiles[0].lo = octasplat_bake::tiled::cell_box(0, 9, m.lmin, m.lmax).0;
    m.tiles[0].hi = octasplat_bake::tiled::cell_box(0, 9, m.lmin, m.lmax).1;
    wd.store(&m).unwrap();
    let err = run_failing(&["tile", "--work", work.to_str().unwrap(), "--index", "0"]);
    assert!(err.contains("planned by an older octabake"), "{err}");
}

/// A tile result of the layout before votes were grouped by owner is not read: merge
/// counts it as not baked, `tile` bakes it again, and the merge then gives the bytes.
#[test]
fn a_tile_result_of_another_layout_is_baked_again() {
    let (dir, input) = torus_input("torus.xyz", 12_000, 2, 0.1);
    let work = dir.path().join("work");
    let w = work.to_str().unwrap();
    let a = dir.path().join("a.osplat");
    run(&bake_args(
        &input,
        &a,
        &["--memory", "1M", "--work", w, "-q"],
    ));
    // Rewritten as layout 2 ended: the footer (its layout 2) and its length, then
    // the marker "OCTATILE" (layout 3 puts the footer's checksum before its own).
    let res = work.join("tiles").join("000001.tile");
    let bytes = std::fs::read(&res).unwrap();
    let n = bytes.len();
    let flen = u64::from_le_bytes(bytes[n - 24..n - 16].try_into().unwrap()) as usize;
    let footer = String::from_utf8(bytes[n - 24 - flen..n - 24].to_vec()).unwrap();
    assert!(footer.contains("\"layout\":3"), "{footer}");
    let footer = footer.replace("\"layout\":3", "\"layout\":2");
    let mut old = bytes[..n - 24 - flen].to_vec();
    old.extend_from_slice(footer.as_bytes());
    old.extend_from_slice(&(footer.len() as u64).to_le_bytes());
    old.extend_from_slice(b"OCTATILE");
    std::fs::write(&res, &old).unwrap();
    let b = dir.path().join("b.osplat");
    let err = run_failing(&["merge", "--work", w, "-o", b.to_str().unwrap(), "-q"]);
    assert!(err.contains("tiles are not baked: 1;"), "{err}");
    let again = run(&["tile", "--work", w, "--index", "1", "-q"]);
    assert!(!String::from_utf8_lossy(&again.stdout).contains("already baked"));
    let rebaked = std::fs::read(&res).unwrap();
    assert!(
        rebaked.windows(10).any(|x| x == b"\"layout\":3"),
        "baked again in this layout"
    );
    run(&["merge", "--work", w, "-o", b.to_str().unwrap(), "-q"]);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

#[test]
fn flipping_a_splat_equals_fitting_it_the_other_way() {
    use octasplat_bake::fit::{FitParams, flipped, splat_of};
    let cloud = torus(20_000, 9, 0.2);
    let pos: Vec<[f32; 3]> = cloud
        .positions
        .iter()
        .map(|p| [p[0] as f32, p[1] as f32, p[2] as f32])
        .collect();
    let nb = octasplat_bake::knn::neighbours(&pos, 24, 4.0, &|_| {});
    let frames = octasplat_bake::normals::frames(&pos, &nb, true, &|_| {});
    use octasplat_bake::fit::*;
    // Level 0's weight and the coarse fits' narrower one (0.7 h).
    for weight_width in [1.0, 0.7] {
        let params = FitParams {
            flat: false,
            include_center: DEFAULT_FIT_INCLUDES_CENTER,
            project_center: DEFAULT_PROJECT_CENTER,
            omega_min: DEFAULT_OMEGA_MIN,
            omega_max: DEFAULT_OMEGA_MAX,
            select_degree: DEFAULT_SELECT_DEGREE,
            curvature_axes: false,
            weight_width,
        };
        let mut same = 0;
        for (i, frame) in frames.iter().enumerate() {
            let (a, _) = splat_of(&pos, &nb, frame, false, i, &params);
            let (b, _) = splat_of(&pos, &nb, frame, true, i, &params);
            if flipped(&a) == b {
                same += 1;
            }
        }
        println!(
            "width {weight_width}: {same} of {} bit-identical",
            pos.len()
        );
        assert!(
            same as f64 >= 0.9999 * pos.len() as f64,
            "width {weight_width}: {same} of {}",
            pos.len()
        );
    }
}

fn write_xyz(path: &Path, cloud: &PointCloud) {
    octasplat_testkit::write_xyz(path, &cloud.positions);
}

/// [`torus`]`(n, seed, noise)` written as XYZ to `name` in a fresh temporary
/// directory: (the directory, the input).
fn torus_input(name: &str, n: usize, seed: u64, noise: f64) -> (tempfile::TempDir, PathBuf) {
    let (dir, input) = octasplat_testkit::temp_path(name);
    write_xyz(&input, &torus(n, seed, noise));
    (dir, input)
}

/// The tile count of `octabake plan`'s stdout: its last line, `tiles N`.
fn planned_tiles(stdout: &str) -> usize {
    stdout
        .lines()
        .last()
        .and_then(|l| l.strip_prefix("tiles "))
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or_else(|| panic!("no `tiles N` line in {stdout}"))
}

fn octabake() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_octabake"))
}

/// A 5 000-point torus written as XYZ and planned (`octabake plan`) into `work`
/// in a fresh temporary directory: (the directory, the input, the work directory).
fn planned_small_torus() -> (tempfile::TempDir, PathBuf, PathBuf) {
    let (dir, input) = torus_input("torus.xyz", 5_000, 2, 0.0);
    let work = dir.path().join("work");
    run(&[
        "plan",
        input.to_str().unwrap(),
        "--work",
        work.to_str().unwrap(),
        "-q",
    ]);
    (dir, input, work)
}

fn run(args: &[&str]) -> std::process::Output {
    let out = octasplat_testkit::run(octabake(), args);
    assert!(
        out.status.success(),
        "octabake {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// `octabake ARGS`, which must fail; returns its stderr.
fn run_failing(args: &[&str]) -> String {
    let out = octasplat_testkit::run(octabake(), args);
    assert!(!out.status.success(), "octabake {args:?} succeeded");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn same_bytes_for_any_tile_order_threads_and_reruns() {
    let (dir, input) = torus_input("torus.xyz", 40_000, 3, 0.1);
    split_run_equals_bake(dir.path(), &[input], "1M");
}

/// The split bake of the inputs: the bunny's raw scans merged (three files
/// in one bake) and a 1 M-point torus.
#[cfg(feature = "shared-data")]
#[test]
fn same_bytes_split_or_not_on_the_raw_bunny_scans_and_a_1m_torus() {
    let raw = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/bunny/raw");
    let scans: Vec<PathBuf> = ["bun000.ply", "bun045.ply", "bun090.ply"]
        .iter()
        .map(|f| raw.join(f))
        .collect();
    for s in &scans {
        assert!(
            s.exists(),
            "{} is missing (the shared-data suite needs ../shared/data)",
            s.display()
        );
    }
    let dir = tempfile::tempdir().unwrap();
    split_run_equals_bake(dir.path(), &scans, "1M");
    let input = dir.path().join("torus-1m.xyz");
    write_xyz(&input, &torus(1_000_000, 21, 0.1));
    split_run_equals_bake(dir.path(), &[input], "96M");
}

/// `octabake bake` against plan + tiles in a shuffled order (alternately 1 and 2
/// threads, one killed mid-run and re-run, one run again, one run twice at once) +
/// merge: the same bytes; merge refuses while tiles are missing.
fn split_run_equals_bake(dir: &Path, inputs: &[PathBuf], memory: &str) {
    let ins: Vec<&str> = inputs.iter().map(|p| p.to_str().unwrap()).collect();
    let single = dir.join("single.osplat");
    let _ = std::fs::remove_file(&single);
    let mut args = vec!["bake"];
    args.extend(&ins);
    args.extend(["-o", single.to_str().unwrap(), "--memory", memory, "-q"]);
    run(&args);
    let work = dir.join("work");
    let _ = std::fs::remove_dir_all(&work);
    let w = work.to_str().unwrap();
    let mut args = vec!["plan"];
    args.extend(&ins);
    args.extend(["--work", w, "--memory", memory, "-q"]);
    let out = run(&args);
    let n = planned_tiles(&String::from_utf8_lossy(&out.stdout));
    assert!(n >= 8, "{n} tiles");
    let mut order: Vec<usize> = (0..n).collect();
    // A fixed shuffle.
    let mut s = 12345u64;
    for i in (1..n).rev() {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        order.swap(i, (s >> 33) as usize % (i + 1));
    }
    // A tile killed while it runs leaves nothing that looks finished.
    let mut child = Command::new(octabake())
        .args(["tile", "--work", w, "--index", &order[0].to_string(), "-q"])
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(30));
    let _ = child.kill();
    let _ = child.wait();
    // Merge refuses while tiles are missing and names them.
    let partial = dir.join("partial.osplat");
    let err = run_failing(&["merge", "--work", w, "-o", partial.to_str().unwrap(), "-q"]);
    assert!(err.contains("tiles are not baked"), "{err}");
    assert!(!partial.exists(), "no partial output");
    for (t, &i) in order.iter().enumerate() {
        let threads = if t % 2 == 0 { "1" } else { "2" };
        run(&[
            "tile",
            "--work",
            w,
            "--index",
            &i.to_string(),
            "--threads",
            threads,
            "-q",
        ]);
    }
    // Run one again: skipped, same result.
    let again = run(&["tile", "--work", w, "--index", &order[1].to_string(), "-q"]);
    assert!(String::from_utf8_lossy(&again.stdout).contains("already baked"));
    // Two copies of one tile at once, after deleting its result.
    let res = work.join("tiles").join(format!("{:06}.tile", order[2]));
    std::fs::remove_file(&res).unwrap();
    let a = Command::new(octabake())
        .args(["tile", "--work", w, "--index", &order[2].to_string(), "-q"])
        .spawn()
        .unwrap();
    let b = Command::new(octabake())
        .args(["tile", "--work", w, "--index", &order[2].to_string(), "-q"])
        .spawn()
        .unwrap();
    for mut c in [a, b] {
        assert!(c.wait().unwrap().success());
    }
    let split = dir.join("split.osplat");
    let _ = std::fs::remove_file(&split);
    run(&["merge", "--work", w, "-o", split.to_str().unwrap(), "-q"]);
    let (x, y) = (
        std::fs::read(&single).unwrap(),
        std::fs::read(&split).unwrap(),
    );
    assert!(x == y, "split bake differs from the single-process bake");
    // No temporary files anywhere in the work directory.
    for e in std::fs::read_dir(work.join("tiles")).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.ends_with(".tmp"), "left over: {name}");
    }
}

#[test]
fn a_killed_bake_resumes_to_the_same_bytes() {
    let (dir, input) = torus_input("torus.xyz", 60_000, 4, 0.1);
    let reference = dir.path().join("ref.osplat");
    run(&bake_args(&input, &reference, &["--memory", "1M", "-q"]));
    let want = std::fs::read(&reference).unwrap();
    let out = dir.path().join("out.osplat");
    let work = octasplat_bake::default_work(&out);
    let tiles_done = |w: &Path| {
        std::fs::read_dir(w.join("tiles"))
            .map(|d| {
                d.filter(|e| {
                    e.as_ref()
                        .is_ok_and(|e| e.file_name().to_string_lossy().ends_with(".tile"))
                })
                .count()
            })
            .unwrap_or(0)
    };
    // Kill with SIGKILL at several points: during the plan, after 1 tile, after 5, ...
    let mut killed_at = Vec::new();
    for target in [0usize, 1, 5, 12] {
        let mut child = Command::new(octabake())
            .args(bake_args(&input, &out, &["--memory", "1M", "-q"]))
            .spawn()
            .unwrap();
        let t0 = std::time::Instant::now();
        loop {
            if child.try_wait().unwrap().is_some() {
                break;
            }
            let done = tiles_done(&work);
            if (target == 0 && work.exists()) || (target > 0 && done >= target) {
                let _ = child.kill();
                let _ = child.wait();
                killed_at.push(done);
                break;
            }
            assert!(t0.elapsed().as_secs() < 120);
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
        assert!(!out.exists() || std::fs::read(&out).unwrap() == want);
    }
    println!("killed with {killed_at:?} tiles done");
    assert!(work.exists(), "a killed bake leaves its work directory");
    let r = run(&bake_args(&input, &out, &["--memory", "1M"]));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("resuming"), "{err}");
    assert!(std::fs::read(&out).unwrap() == want, "resumed bake differs");
    assert!(
        !work.exists(),
        "the default work directory is removed at the end"
    );
}

/// `octabake ARGS` with stderr piped (not a terminal: plain progress lines) and
/// `OCTABAKE_PROGRESS_SECS=secs`; panics unless it succeeds. Returns stdout and stderr.
fn run_logged(args: &[&str], secs: &str) -> (String, String) {
    let out = Command::new(octabake())
        .args(args)
        .env("OCTABAKE_PROGRESS_SECS", secs)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "octabake {args:?}: {err}");
    (String::from_utf8_lossy(&out.stdout).into_owned(), err)
}

/// The progress lines of a log: those that carry an ETA.
fn progress_lines(err: &str) -> Vec<&str> {
    err.lines()
        .filter(|l| l.starts_with("octabake: ") && l.contains(", ETA "))
        .collect()
}

/// Issue 10: with stderr in a log file, `bake` prints plain lines with the stage, tiles
/// done and total (resumed ones counted apart), points per second and an ETA for the
/// whole bake, at most one per interval; `tile` and `merge` report theirs; `--quiet`
/// prints none.
#[test]
fn a_logged_bake_prints_tiles_rate_and_a_whole_bake_eta_at_the_interval() {
    let (dir, input) = torus_input("torus.xyz", 30_000, 5, 0.1);
    let inp = input.to_str().unwrap();
    let work = dir.path().join("work");
    let w = work.to_str().unwrap();
    let (plan, _) = run_logged(&["plan", inp, "--work", w, "--memory", "1M", "-q"], "0");
    let n = planned_tiles(&plan);
    assert!(n >= 4, "{n} tiles");
    // Two tiles baked beforehand; `tile` reports the points it fits (interval 0: every event).
    run_logged(&["tile", "--work", w, "--index", "0", "-q"], "0");
    let (_, err) = run_logged(&["tile", "--work", w, "--index", "1"], "0");
    let lines = progress_lines(&err);
    assert!(
        lines.iter().any(|l| l.contains("tile 1: 0 of "))
            && lines
                .iter()
                .any(|l| l.contains("points fitted (100 %)") && l.contains(" points/s")),
        "{err}"
    );
    assert!(!err.contains("whole bake"), "{err}");

    // The bake resumes the plan and the two tiles.
    let out = dir.path().join("out.osplat");
    let (_, err) = run_logged(
        &bake_args(&input, &out, &["--memory", "1M", "--work", w]),
        "0",
    );
    let lines = progress_lines(&err);
    assert!(err.contains("resuming the bake"), "{err}");
    assert!(
        lines.iter().all(|l| l.contains(" (whole bake)")),
        "every line's ETA is the whole bake's:\n{err}"
    );
    for k in 2..n {
        let want = format!("octabake: tiles {k}/{n} (2 resumed), ");
        assert!(
            lines.iter().any(|l| l.starts_with(&want)),
            "no line {want:?} in\n{err}"
        );
    }
    // Points per second once a tile is baked in this run.
    assert!(
        lines.iter().any(
            |l| l.starts_with(&format!("octabake: tiles 3/{n} (2 resumed), "))
                && l.contains(" points/s")
                && !l.contains("- points/s")
        ),
        "{err}"
    );
    assert!(
        lines.iter().any(
            |l| l.contains(&format!("tiles {n}/{n} (2 resumed), merge "))
                && l.contains("tile splats written")
        ),
        "{err}"
    );
    assert!(
        err.contains(&format!("{n} tiles (2 already baked)")),
        "{err}"
    );

    // A separate merge reports the splats it writes, and its summary its own wall
    // time and peak (it printed "total 0.000 s, peak n/a").
    let merged = dir.path().join("merged.osplat");
    let t0 = std::time::Instant::now();
    let (summary, err) = run_logged(&["merge", "--work", w, "-o", merged.to_str().unwrap()], "0");
    let wall = t0.elapsed().as_secs_f64();
    let total_line = summary
        .lines()
        .find(|l| l.starts_with("total "))
        .unwrap_or_else(|| panic!("no total line in {summary}"));
    let total: f64 = total_line
        .strip_prefix("total ")
        .and_then(|l| l.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("{total_line}"));
    assert!(
        total > 0.0 && total <= wall,
        "{total_line}, wall {wall:.3} s"
    );
    assert!(!total_line.contains("n/a"), "{total_line}");
    assert!(
        progress_lines(&err)
            .iter()
            .any(|l| l.starts_with("octabake: merge ") && l.contains("tile splats written")),
        "{err}"
    );
    assert_eq!(
        std::fs::read(&merged).unwrap(),
        std::fs::read(&out).unwrap()
    );

    // A long interval: no line in a bake this short (not one per tile), the summary
    // line as before; --quiet: nothing at all.
    let again = dir.path().join("again.osplat");
    let (_, err) = run_logged(&bake_args(&input, &again, &["--memory", "1M"]), "3600");
    assert!(progress_lines(&err).is_empty(), "{err}");
    assert!(
        err.contains(&format!("{n} tiles (0 already baked)")),
        "{err}"
    );
    let quiet = dir.path().join("quiet.osplat");
    let (_, err) = run_logged(&bake_args(&input, &quiet, &["--memory", "1M", "-q"]), "0");
    assert!(err.is_empty(), "{err}");
}

#[test]
fn sigint_and_sigterm_leave_no_temporary_output() {
    let (dir, input) = torus_input("torus.xyz", 60_000, 6, 0.1);
    for (sig, keep) in [("INT", false), ("TERM", false), ("INT", true)] {
        let out = dir.path().join("out.osplat");
        let kept = dir.path().join("kept");
        let mut args = bake_args(&input, &out, &["--memory", "1M", "-q"]);
        if keep {
            args.extend(["--work", kept.to_str().unwrap()]);
        }
        let child = Command::new(octabake())
            .args(&args)
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let work = if keep {
            kept.clone()
        } else {
            octasplat_bake::default_work(&out)
        };
        let t0 = std::time::Instant::now();
        while !work.join("manifest.json").exists() {
            assert!(t0.elapsed().as_secs() < 60);
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        std::thread::sleep(std::time::Duration::from_millis(150));
        Command::new("kill")
            .args([&format!("-{sig}"), &child.id().to_string()])
            .status()
            .unwrap();
        let o = child.wait_with_output().unwrap();
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        let left: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".tmp") || n.ends_with(".work") || n == "out.osplat")
            .collect();
        assert!(left.is_empty(), "SIG{sig}: left {left:?}");
        if keep {
            assert!(kept.join("manifest.json").exists(), "--work is kept");
            assert!(err.contains("is kept"), "{err}");
            std::fs::remove_dir_all(&kept).unwrap();
        }
    }
}

#[test]
fn another_versions_manifest_is_refused() {
    let (_dir, input, work) = planned_small_torus();
    let mpath = work.join("manifest.json");
    let text = std::fs::read_to_string(&mpath).unwrap();
    let v = format!("\"version\": \"{}\"", env!("CARGO_PKG_VERSION"));
    assert!(text.contains(&v));
    std::fs::write(&mpath, text.replace(&v, "\"version\": \"0.0.1\"")).unwrap();
    let err = run_failing(&["tile", "--work", work.to_str().unwrap(), "--index", "0"]);
    assert!(err.contains("written by octabake 0.0.1"), "{err}");
    // A changed input is another bake: plan refuses the work directory.
    write_xyz(&input, &torus(5_000, 3, 0.0));
    std::fs::write(
        &mpath,
        std::fs::read_to_string(&mpath)
            .unwrap()
            .replace("\"0.0.1\"", &format!("\"{}\"", env!("CARGO_PKG_VERSION"))),
    )
    .unwrap();
    let err = run_failing(&[
        "plan",
        input.to_str().unwrap(),
        "--work",
        work.to_str().unwrap(),
    ]);
    assert!(err.contains("another bake"), "{err}");
}

#[test]
fn in_memory_bake_uses_a_private_work_directory() {
    // bake_files with an explicit work dir keeps it; the same call again resumes.
    let (dir, input) = torus_input("t.xyz", 8_000, 8, 0.0);
    let work = dir.path().join("w");
    let o = BakeOptions {
        run: octasplat_bake::RunOptions {
            work: Some(work.clone()),
            ..opts(TINY).run
        },
        ..opts(TINY)
    };
    let out = dir.path().join("o.osplat");
    let a = bake_files(std::slice::from_ref(&input), &out, &o).unwrap();
    assert!(work.join("manifest.json").exists());
    let bytes = std::fs::read(&out).unwrap();
    std::fs::remove_file(&out).unwrap();
    let b = bake_files(std::slice::from_ref(&input), &out, &o).unwrap();
    assert_eq!(bytes, std::fs::read(&out).unwrap());
    assert_eq!(a.tiles, b.tiles);
}

/// The real raw range scans of the bunny (bun000, bun045, bun090), registered with
/// `bun.conf` and merged: overlapping, noisy, uneven. Tiled equals in-core per point.
/// (Measured: 105 tiles, 99.914 % within 0.1°, 95 points of 110 728 in the used set
/// of one bake only, none flipped. Before the merge joined the tiles' pieces by
/// Kruskal, a band where the scans overlap came out flipped: 786 splats.)
#[cfg(feature = "shared-data")]
#[test]
fn tiled_equals_in_core_on_the_merged_raw_bunny_scans() {
    let raw = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/bunny/raw");
    let conf = raw.join("bun.conf");
    let text = std::fs::read_to_string(&conf).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (the shared-data suite needs ../shared/data)",
            conf.display()
        )
    });
    let mut cloud = PointCloud::default();
    for line in text.lines().filter(|l| l.starts_with("bmesh ")) {
        let f: Vec<&str> = line.split_whitespace().collect();
        let path = raw.join(f[1]);
        if !path.exists() {
            continue;
        }
        let v: Vec<f64> = f[2..9].iter().map(|x| x.parse().unwrap()).collect();
        let (t, [qx, qy, qz, qw]) = ([v[0], v[1], v[2]], [v[3], v[4], v[5], v[6]]);
        let scan = octasplat_bake::io::read(&path, None, &|_, _| {}).unwrap();
        cloud.positions.extend(scan.positions.iter().map(|p| {
            let r = octasplat_testkit::rotate([qw, qx, qy, qz], *p);
            [0, 1, 2].map(|a| r[a] + t[a])
        }));
    }
    assert!(
        cloud.positions.len() > 100_000,
        "{} points",
        cloud.positions.len()
    );
    let tiles = tiles_of(&cloud, TINY);
    assert!(tiles >= 8, "only {tiles} tiles");
    let a = bake_cloud(&cloud, &opts(BIG)).unwrap();
    let b = bake_cloud(&cloud, &opts(TINY)).unwrap();
    println!("merged raw bunny scans: {tiles} tiles");
    assert_eq!(a.summary.components, b.summary.components, "components");
    let (f, flipped, _) = compare("merged raw bunny scans", &a, &b);
    assert!(f >= 0.999, "{:.4} % within 0.1°", 100.0 * f);
    assert_eq!(flipped, 0, "splats flipped against the in-core bake");
}
