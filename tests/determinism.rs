//! Determinism: the same scenario and seed give a byte-identical
//! `summary.json` (`servocell run --reproducible`), with projected noise and with
//! rendered sensing on each render backend present.

mod common;

use std::process::Command;

use common::scenario_path as scenario;

/// Run `args` twice into two folders; both summary.json files, byte for byte.
fn twice(tag: &str, args: &[&str]) -> (Vec<u8>, Vec<u8>) {
    let mut out = Vec::new();
    for k in 0..2 {
        let dir =
            std::env::temp_dir().join(format!("servocell-det-{tag}-{k}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let o = Command::new(env!("CARGO_BIN_EXE_servocell"))
            .args(args)
            .args([
                "--out",
                dir.to_str().unwrap(),
                "--reproducible",
                "--no-mcap",
                "--no-plots",
            ])
            .output()
            .expect("binary runs");
        // 0: expectations met, 1: not met (a noisy run may miss them); 2 is an error.
        assert!(
            matches!(o.status.code(), Some(0 | 1)),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        out.push(std::fs::read(dir.join("summary.json")).unwrap());
        let _ = std::fs::remove_dir_all(&dir);
    }
    (out.remove(0), out.remove(0))
}

/// The render backends this machine has (`servocell bench render` draws a frame).
fn backends_present() -> Vec<&'static str> {
    ["gl", "vulkan"]
        .into_iter()
        .filter(|backend| {
            let probe = Command::new(env!("CARGO_BIN_EXE_servocell"))
                .args(["bench", "render", "--backend", backend, "--frames", "1"])
                .output()
                .expect("binary runs");
            if !probe.status.success() {
                eprintln!(
                    "SKIPPED {backend}: {}",
                    String::from_utf8_lossy(&probe.stderr)
                );
            }
            probe.status.success()
        })
        .collect()
}

#[test]
fn noisy_projected_runs_are_byte_identical() {
    // sim1 with the seeded pixel noise of the noise scenario variant: the noise
    // streams come from the seed alone.
    let path = scenario("sim1_planar.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let noisy = text.replace("pixel_noise_px = 0.0", "pixel_noise_px = 0.3");
    assert_ne!(noisy, text, "sim1 has a pixel_noise_px field");
    let tmp = std::env::temp_dir().join(format!("servocell-det-noisy-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let file = tmp.join("sim1_noisy.toml");
    std::fs::write(&file, noisy).unwrap();
    let (a, b) = twice("noisy", &["run", file.to_str().unwrap()]);
    assert_eq!(a, b);
    let v: serde_json::Value = serde_json::from_slice(&a).unwrap();
    assert!(
        v["wall_time_s"].is_null(),
        "--reproducible drops the wall time"
    );
    assert!(v["sim_time_s"].as_f64().unwrap() > 0.0);
}

#[test]
fn rendered_runs_are_byte_identical_on_each_backend() {
    let mut tested = 0;
    for backend in backends_present() {
        let path = scenario("sim1_planar.toml");
        let (a, b) = twice(
            backend,
            &[
                "run",
                path.to_str().unwrap(),
                "--sensing",
                "rendered",
                "--backend",
                backend,
            ],
        );
        assert_eq!(a, b, "{backend}");
        let v: serde_json::Value = serde_json::from_slice(&a).unwrap();
        assert_eq!(v["render"]["backend"], backend);
        assert_eq!(v["status"], "converged");
        tested += 1;
    }
    assert!(tested > 0, "no render backend at all");
}

/// A coaxial target on rendered frames, on each backend present (`--backend` reaches
/// the coaxial loop's renderer: the summary names it).
#[test]
fn rendered_coaxial_runs_are_byte_identical_on_each_backend() {
    let path = scenario("coaxial_rendered.toml");
    let mut tested = 0;
    for backend in backends_present() {
        let tag = format!("coaxial-{backend}");
        let (a, b) = twice(&tag, &["run", path.to_str().unwrap(), "--backend", backend]);
        assert_eq!(a, b, "{backend}");
        let v: serde_json::Value = serde_json::from_slice(&a).unwrap();
        assert_eq!(v["sensing"], "rendered");
        assert_eq!(v["render"]["backend"], backend);
        assert_eq!(v["status"], "converged");
        assert!(v["coaxial"]["k_estimate"].is_array());
        tested += 1;
    }
    assert!(tested > 0, "no render backend at all");
}
