//! The GUI in a real window under Xvfb (a real X server; the software Vulkan adapter draws):
//! `forcelab gui --exit-after S --screenshot FILE.png` opens, plays, survives a resize to a few
//! pixels and back and a minimise/restore, writes a screenshot that shows the arm, the plots and
//! the sliders, and exits cleanly. Without a display, `forcelab` says so and points to the
//! headless commands.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::{Child, Command, Stdio};
use std::time::Duration;

use forcelab_tests::{forcelab_bin, repo_root, scratch_dir};

/// An Xvfb server on a free display number, killed on drop.
struct Xvfb {
    child: Child,
    display: String,
}

impl Xvfb {
    /// Xvfb picks the display itself (`-displayfd`: it skips numbers in use, and clears a lock
    /// whose process is gone) and writes the number on its stdout once it accepts clients.
    /// (Scanning for a number without a socket or lock file ran out on a machine where killed
    /// servers had left 40 stale ones behind.)
    fn start() -> Self {
        use std::io::BufRead;
        let mut child = Command::new("Xvfb")
            .args(["-displayfd", "1", "-screen", "0", "1600x1000x24", "-nolisten", "tcp"])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("Xvfb (Debian: xvfb; scripts/setup.sh installs it)");
        let stdout = child.stdout.take().expect("stdout is piped");
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut line = String::new();
            let _ = std::io::BufReader::new(stdout).read_line(&mut line);
            let _ = tx.send(line);
        });
        match rx.recv_timeout(Duration::from_secs(20)) {
            Ok(line) if line.trim().parse::<u32>().is_ok() => Self {
                child,
                display: format!(":{}", line.trim()),
            },
            other => {
                let _ = child.kill();
                let _ = child.wait();
                panic!("Xvfb did not report a display within 20 s: {other:?}");
            }
        }
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn gui_command(display: Option<&str>) -> Command {
    let mut cmd = Command::new(forcelab_bin());
    cmd.current_dir(repo_root())
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("DISPLAY");
    let runtime = scratch_dir("gui-xdg");
    cmd.env("XDG_RUNTIME_DIR", &runtime).env("XDG_CACHE_HOME", &runtime);
    if std::env::var_os("WGPU_BACKEND").is_none() {
        cmd.env("WGPU_BACKEND", "vulkan");
    }
    if let Some(d) = display {
        cmd.env("DISPLAY", d);
    }
    cmd
}

/// Share of pixels in a region that differ from its most common colour.
fn busy_fraction(image: &image::RgbaImage, x0: u32, y0: u32, x1: u32, y1: u32) -> f64 {
    let mut counts = std::collections::HashMap::new();
    for y in y0..y1 {
        for x in x0..x1 {
            *counts.entry(image.get_pixel(x, y).0).or_insert(0usize) += 1;
        }
    }
    let total = ((x1 - x0) * (y1 - y0)) as usize;
    let most = counts.values().copied().max().unwrap_or(0);
    1.0 - most as f64 / total as f64
}

#[test]
fn window_plays_survives_resize_and_minimise_and_screenshots() {
    let x = Xvfb::start();
    let dir = scratch_dir("gui-window");
    let png = dir.join("gui.png");
    let out = gui_command(Some(&x.display))
        .args([
            "gui",
            "builtin:paper-crack-integral",
            "--exit-after",
            "6",
            "--stress-window",
            "--screenshot",
        ])
        .arg(&png)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "exit {:?}: {stderr}", out.status);
    assert!(stderr.contains("screenshot: wrote"), "{stderr}");
    let image = image::open(&png).unwrap().to_rgba8();
    let (w, h) = image.dimensions();
    assert!(w >= 1200 && h >= 650, "the window came back to its size: {w}x{h}");
    // The layout: sliders on the left, the 3-D view in the middle, plots at the bottom.
    let sliders = busy_fraction(&image, 0, 80, 280, h / 2);
    let viewport = busy_fraction(&image, w / 2 - 150, h / 4, w / 2 + 150, h / 2);
    let plots = busy_fraction(&image, 320, h - 200, w - 20, h - 20);
    assert!(sliders > 0.05, "slider panel looks empty ({sliders})");
    assert!(viewport > 0.2, "3-D view looks empty ({viewport})");
    assert!(plots > 0.03, "plots look empty ({plots})");
}

#[test]
fn without_a_display_it_says_so_and_points_to_the_headless_commands() {
    for args in [vec!["gui"], vec![]] {
        let out = gui_command(None).args(&args).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?}");
        assert!(stderr.contains("no display"), "{args:?}: {stderr}");
        assert!(stderr.contains("forcelab run SCENARIO"), "{stderr}");
        assert!(stderr.contains("forcelab render"), "{stderr}");
    }
}

/// `--bench-frames N --bench-rounds R` alternates the floor and the full window in R blocks
/// and prints every round's ratio; a round count the frames cannot cover is refused before the
/// window opens.
#[test]
fn the_frame_bench_alternates_floor_and_full_window_in_rounds() {
    let x = Xvfb::start();
    let out = gui_command(Some(&x.display))
        .args([
            "gui",
            "builtin:paper-crack-integral",
            "--bench-frames",
            "6",
            "--bench-rounds",
            "3",
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "exit {:?}: {stderr}", out.status);
    assert!(stdout.contains("gui bench: 6 frames each, in 3 round(s)"), "{stdout}");
    let line = stdout
        .lines()
        .find(|l| l.contains("ratio by round"))
        .unwrap_or_else(|| panic!("no per-round line: {stdout}"));
    let (each, median) = line.split_once(": ").unwrap().1.split_once("; median ").unwrap();
    let ratios: Vec<f64> = each.split(", ").map(|v| v.parse().unwrap()).collect();
    assert_eq!(ratios.len(), 3, "{line}");
    assert!(ratios.iter().all(|r| r.is_finite() && *r > 0.0), "{line}");
    let median: f64 = median.trim().parse().unwrap();
    assert!(ratios.contains(&median), "the median of three is one of them: {line}");
    assert!(stdout.contains("paused:"), "{stdout}");

    let refused = gui_command(Some(&x.display))
        .args([
            "gui",
            "builtin:paper-crack-integral",
            "--bench-frames",
            "2",
            "--bench-rounds",
            "3",
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(!refused.status.success());
    assert!(stderr.contains("--bench-rounds 3: expected 1 to 2"), "{stderr}");
}
