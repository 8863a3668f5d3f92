//! Shared by the test binaries (each uses part of it): the shipped scenarios, temporary
//! folders, a renderer or a skip, a run checked against its scenario's `[expect]`, and
//! the fuzz tests' mutations, the recordings' JSON-schema validator and their
//! descriptor-driven protobuf decoder.
#![allow(dead_code)]

pub mod json_schema;
pub mod mutation;
pub mod protobuf;

use std::path::{Path, PathBuf};

use servocell::geometry::Camera;
use servocell::render::{RenderSettings, Renderer};
use servocell::scenario::Scenario;
use servocell::servo::{run, RunOptions, RunOutput};

/// The repository's root.
pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The path of a shipped scenario (`"sim1_planar.toml"`).
pub fn scenario_path(name: &str) -> PathBuf {
    root().join("scenarios").join(name)
}

/// A shipped scenario, loaded and checked (a test fails with the loader's message).
pub fn load(name: &str) -> Scenario {
    Scenario::load(&scenario_path(name)).unwrap_or_else(|e| panic!("{e}"))
}

/// A shipped scenario's text and path, for variants of it.
pub fn scenario_text(name: &str) -> (String, PathBuf) {
    let path = scenario_path(name);
    let text = std::fs::read_to_string(&path).unwrap();
    (text, path)
}

/// A fresh, empty temporary folder of this test binary for `tag`.
pub fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "servocell-{}-{tag}-{}",
        env!("CARGO_CRATE_NAME"),
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Run a shipped scenario; the test fails unless the run meets the scenario's
/// `[expect]`.
pub fn run_checked(name: &str) -> RunOutput {
    let s = load(name);
    let out = run(&s, &RunOptions::default());
    let expect = s
        .file
        .expect
        .as_ref()
        .expect("shipped scenarios state their expectations");
    if let Err(failures) = expect.check(&out.summary) {
        panic!(
            "{name}: {}\n{}",
            failures.join("\n"),
            out.summary.one_line()
        );
    }
    out
}

/// Whether a test without any graphics adapter may skip (`SERVOCELL_ALLOW_NO_GPU=1`).
pub fn may_skip_without_gpu() -> bool {
    std::env::var("SERVOCELL_ALLOW_NO_GPU").as_deref() == Ok("1")
}

/// A renderer on any backend; without one the test fails unless
/// `SERVOCELL_ALLOW_NO_GPU=1`, when it prints why it is skipped.
pub fn renderer(camera: &Camera, settings: &RenderSettings) -> Option<Renderer> {
    match Renderer::new(camera, settings) {
        Ok(r) => {
            eprintln!("rendering with {}", r.info());
            Some(r)
        }
        Err(e) => {
            if may_skip_without_gpu() {
                eprintln!("SKIPPED: no graphics adapter: {e}");
                None
            } else {
                panic!("no graphics adapter ({e}); set SERVOCELL_ALLOW_NO_GPU=1 to skip");
            }
        }
    }
}

/// [`renderer`] with the scenario's camera and render settings.
pub fn scenario_renderer(s: &Scenario) -> Option<Renderer> {
    renderer(
        &s.camera,
        &servocell::scenario::scenario_settings(s, None).unwrap(),
    )
}
