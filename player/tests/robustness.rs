//! `octaplay` against data loss and unclear errors (issue 13): `--png` never replaces
//! the input (any spelling), a directory given as the file says so, and every cause of
//! an error appears once.

use octasplat_testkit::failure_stderr as stderr;
use std::process::Output;

fn octaplay(args: &[&std::ffi::OsStr]) -> Output {
    octasplat_testkit::run_cpu(env!("CARGO_BIN_EXE_octaplay"), args)
}

#[test]
fn png_output_never_replaces_the_input() {
    let (dir, file) = octasplat_testkit::temp_path("scene.osplat");
    std::fs::write(&file, b"not really a splat file, but it must survive").unwrap();
    let before = std::fs::read(&file).unwrap();
    std::fs::hard_link(&file, dir.path().join("hard.png")).unwrap();
    std::os::unix::fs::symlink(&file, dir.path().join("link.png")).unwrap();
    for out in [
        file.clone(),
        dir.path().join(".").join("scene.osplat"),
        dir.path().join("hard.png"),
        dir.path().join("link.png"),
    ] {
        let err = stderr(&octaplay(&[
            file.as_os_str(),
            "--png".as_ref(),
            out.as_os_str(),
        ]));
        assert!(err.contains("is the input"), "{}: {err}", out.display());
        assert_eq!(std::fs::read(&file).unwrap(), before);
    }
}

#[test]
fn a_directory_as_the_file_says_so_and_each_cause_appears_once() {
    let (dir, png) = octasplat_testkit::temp_path("out.png");
    let sub = dir.path().join("d.osplat");
    std::fs::create_dir(&sub).unwrap();
    let err = stderr(&octaplay(&[
        sub.as_os_str(),
        "--png".as_ref(),
        png.as_os_str(),
        "--eye".as_ref(),
        "1,1,1".as_ref(),
    ]));
    assert!(err.contains("is a directory"), "{err}");
    assert!(!err.contains("os error 19"), "{err}");
    assert_eq!(err.matches("is a directory").count(), 1, "{err}");
    let missing = dir.path().join("nope.osplat");
    let err = stderr(&octaplay(&[
        missing.as_os_str(),
        "--png".as_ref(),
        png.as_os_str(),
    ]));
    assert_eq!(err.matches("No such file").count(), 1, "{err}");
    assert!(!png.exists());
}
