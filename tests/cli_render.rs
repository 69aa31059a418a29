//! `forcelab render`: a frame simulated to a time and rendered offscreen on the software
//! adapter, its legend, the frame-time benchmark, and the errors for bad input.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use forcelab_tests::{forcelab, scratch_dir};

#[test]
fn renders_a_png_of_the_requested_size() {
    let dir = scratch_dir("render");
    let png = dir.join("crack.png");
    let run = forcelab(&[
        "render",
        "builtin:paper-crack-integral",
        "--time",
        "2",
        "--out",
        png.to_str().unwrap(),
        "--size",
        "400x240",
        "--ghost",
        "builtin:conventional-impedance-crack",
    ]);
    assert!(run.success, "{}", run.stderr);
    assert!(run.stdout.contains("t = 2.0000 s"), "{}", run.stdout);
    let image = image::open(&png).unwrap().to_rgba8();
    assert_eq!(image.dimensions(), (400, 240));
    // Not blank: the background, the arm, the surface, the legend's text.
    let mut colours: Vec<[u8; 4]> = image.pixels().map(|p| p.0).collect();
    colours.sort_unstable();
    colours.dedup();
    assert!(colours.len() > 50, "{} distinct colours", colours.len());
    // The legend's dark text sits in the top-left corner.
    let dark = (0..120)
        .flat_map(|x| (0..20).map(move |y| (x, y)))
        .filter(|&(x, y)| image.get_pixel(x, y).0[..3].iter().all(|&c| c < 60))
        .count();
    assert!(dark > 10, "no legend text");
}

#[test]
fn bench_frames_prints_statistics() {
    let run = forcelab(&[
        "render",
        "builtin:paper-sinusoid",
        "--time",
        "1",
        "--size",
        "320x180",
        "--bench-frames",
        "5",
    ]);
    assert!(run.success, "{}", run.stderr);
    assert!(run.stdout.contains("bench: 5 frames at 320x180"), "{}", run.stdout);
    assert!(run.stdout.contains("median"), "{}", run.stdout);
}

#[test]
fn bad_input_is_a_clear_error() {
    let dir = scratch_dir("render-bad");
    let out = dir.join("x.png");
    let out = out.to_str().unwrap();
    for (args, expect) in [
        (vec!["--time", "100", "--out", out], "--time 100: expected 0..6"),
        (
            vec!["--time", "1", "--out", out, "--size", "0x10"],
            "expected a size of 1..8192 pixels",
        ),
        (
            vec!["--time", "1", "--out", out, "--camera", "zoom=2"],
            "unknown camera key `zoom`",
        ),
        (
            vec!["--time", "1", "--out", "/nonexistent-dir/x.png"],
            "cannot create /nonexistent-dir/x.png",
        ),
        (vec!["--time", "1"], "nothing to do"),
    ] {
        let mut all = vec!["render", "builtin:paper-crack-integral"];
        all.extend(args);
        let run = forcelab(&all);
        assert!(!run.success, "{all:?} succeeded");
        assert!(run.stderr.contains(expect), "{all:?}: {}", run.stderr);
    }
}

#[test]
fn no_adapter_names_the_backends_tried() {
    // Metal does not exist on Linux: with only it enabled, no adapter can be found.
    let bin = forcelab_tests::forcelab_bin();
    let dir = scratch_dir("render-noadapter");
    let out = std::process::Command::new(bin)
        .args(["render", "builtin:paper-crack-integral", "--out"])
        .arg(dir.join("x.png"))
        .env("WGPU_BACKEND", "metal")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        stderr.contains("no GPU adapter found (backends tried: METAL"),
        "{stderr}"
    );
    assert!(stderr.contains("mesa-vulkan-drivers"), "{stderr}");
}

/// Without a desktop session (no XDG_RUNTIME_DIR) the graphics stack's own complaint does not
/// reach the user: "error:" on stderr is ForceLab's alone.
#[test]
fn no_runtime_dir_means_no_stray_error_lines() {
    let dir = forcelab_tests::scratch_dir("render-no-xdg");
    let out = std::process::Command::new(forcelab_tests::forcelab_bin())
        .env_remove("XDG_RUNTIME_DIR")
        .args([
            "render",
            "builtin:paper-crack-integral",
            "--time",
            "0.5",
            "--size",
            "160x90",
            "--out",
        ])
        .arg(dir.join("frame.png"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(!err.contains("error:"), "{err}");
}
