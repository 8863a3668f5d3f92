//! Natural planar targets (`target.kind = "textured"`, thesis §6.2.3): the scenario's
//! checks (by file and field) and the renderer's textured planes against the texture
//! resampled through the exact camera model, with mipmapped sampling that averages a
//! minified texture instead of aliasing it.

mod common;

use std::sync::Arc;

use image::{GrayImage, Rgb, RgbImage};
use nalgebra::{Isometry3, Point3, Vector2, Vector3};
use servocell::geometry::{Camera, Intrinsics};
use servocell::render::world::look_at;
use servocell::render::{Light, RenderSettings, Scene, TexturedPlane};
use servocell::scenario::{render_view, Scenario, ViewKind};

fn fixture() -> std::path::PathBuf {
    common::root().join("tests/data/textured/poster_free.toml")
}

fn fixture_text() -> String {
    std::fs::read_to_string(fixture()).unwrap()
}

/// The fixture with `from` replaced by `to`, checked (strict: as `run` loads it).
fn variant(from: &str, to: &str) -> String {
    let text = fixture_text();
    assert!(text.contains(from), "{from}");
    match Scenario::from_toml(&text.replace(from, to), &fixture()) {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_missing_texture_is_named_with_its_file_and_field() {
    let e = variant("poster.png", "no_such.png");
    assert!(e.contains("field `target.texture`"), "{e}");
    assert!(e.contains("no_such.png: cannot read the image"), "{e}");
    assert!(e.contains("poster_free.toml"), "{e}");
}

#[test]
fn an_unreadable_texture_is_refused() {
    let dir = common::tmpdir("unreadable");
    let bad = dir.join("bad.png");
    std::fs::write(&bad, b"not a png at all").unwrap();
    let text = fixture_text().replace(
        "../../../assets/textures/poster.png",
        &bad.display().to_string(),
    );
    let e = Scenario::from_toml(&text, &fixture())
        .unwrap_err()
        .to_string();
    assert!(e.contains("field `target.texture`"), "{e}");
    assert!(e.contains("bad.png: cannot read the image"), "{e}");
}

#[test]
fn a_texture_with_too_few_corners_is_refused() {
    let dir = common::tmpdir("few_corners");
    // A grey field with one dark square: its four corners only.
    let few = dir.join("square.png");
    RgbImage::from_fn(200, 150, |x, y| {
        let v = if (60..120).contains(&x) && (40..100).contains(&y) {
            30
        } else {
            200
        };
        Rgb([v, v, v])
    })
    .save(&few)
    .unwrap();
    let text = fixture_text().replace(
        "../../../assets/textures/poster.png",
        &few.display().to_string(),
    );
    let e = Scenario::from_toml(&text, &fixture())
        .unwrap_err()
        .to_string();
    assert!(e.contains("field `target.texture`"), "{e}");
    assert!(
        e.contains("square.png: 4 corners found in the image"),
        "{e}"
    );
    // The shipped textures have plenty.
    for name in ["poster.png", "cobbles.png"] {
        let grey = image::open(common::root().join("assets/textures").join(name))
            .unwrap()
            .to_luma8();
        let n = servocell::vision::corners::detect_corners(&grey, &Default::default()).len();
        assert_eq!(n, 50, "{name}");
    }
}

#[test]
fn widths_must_be_positive() {
    for w in ["0.0", "-0.2", "nan", "inf"] {
        let e = variant("width_m = 0.4", &format!("width_m = {w}"));
        assert!(
            e.contains("field `target.width_m`: must be a positive finite length"),
            "{w}: {e}"
        );
    }
    let e = variant("width_m = 0.4\n", "");
    assert!(e.contains("field `target.width_m`: missing"), "{e}");
}

#[test]
fn the_fields_of_other_kinds_are_refused_and_vice_versa() {
    let e = variant("width_m = 0.4", "width_m = 0.4\nsquare_side_m = 0.2");
    assert!(
        e.contains("field `target.square_side_m`: not used by textured targets"),
        "{e}"
    );
    let (text, path) = common::scenario_text("sim1_planar.toml");
    let text = text.replace("square_side_m = 0.4", "square_side_m = 0.4\nwidth_m = 0.4");
    let e = Scenario::from_toml(&text, &path).unwrap_err().to_string();
    assert!(
        e.contains("field `target.width_m`: used by textured targets only"),
        "{e}"
    );
}

#[test]
fn the_cli_refuses_a_missing_texture_with_exit_2() {
    let dir = common::tmpdir("cli");
    let file = dir.join("missing.toml");
    let text = fixture_text().replace("../../../assets/textures/poster.png", "gone.png");
    std::fs::write(&file, text).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_servocell"))
        .arg("validate")
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("target.texture") && err.contains("gone.png"),
        "{err}"
    );
}

#[test]
fn the_target_is_the_image_at_its_physical_size() {
    let (s, errors) = Scenario::load_for_viewing(&fixture()).unwrap();
    assert!(errors.is_empty(), "{errors:?}");
    let t = s.texture.as_ref().expect("a textured target");
    assert_eq!(t.image.dimensions(), (800, 600));
    assert_eq!(t.width_m, 0.4);
    assert!((t.height_m - 0.3).abs() < 1e-12);
    // The corners outline the image; texel centres map inside them.
    assert_eq!(s.points[2], Point3::new(0.2, 0.15, 0.0));
    let p = t.plane_point(-0.5, -0.5);
    assert!((p - Point3::new(-0.2, -0.15, 0.0)).norm() < 1e-12);
}

fn camera() -> Camera {
    Camera::vga(Intrinsics {
        fx: 458.0,
        fy: 462.0,
        skew: 0.0,
        cx: 323.0,
        cy: 237.0,
    })
}

fn flat_light() -> Light {
    Light {
        direction: Vector3::z(),
        ambient: 1.0,
        diffuse: 0.0,
    }
}

/// The texture's bilinear value (luminance of the grey texture) at the plane point
/// `(x, y)` of a plane `[−w/2, w/2] × [−h/2, h/2]`.
fn bilinear(tex: &GrayImage, width_m: f64, x: f64, y: f64) -> Option<f64> {
    let (w, h) = tex.dimensions();
    let height_m = width_m * h as f64 / w as f64;
    let u = (x / width_m + 0.5) * w as f64 - 0.5;
    let v = (y / height_m + 0.5) * h as f64 - 0.5;
    if u < 0.0 || v < 0.0 || u > (w - 1) as f64 || v > (h - 1) as f64 {
        return None;
    }
    let (i, j) = (u.floor() as u32, v.floor() as u32);
    let (fx, fy) = (u - i as f64, v - j as f64);
    let g = |a: u32, b: u32| tex.get_pixel(a.min(w - 1), b.min(h - 1)).0[0] as f64;
    let a = g(i, j) + fx * (g(i + 1, j) - g(i, j));
    let b = g(i, j + 1) + fx * (g(i + 1, j + 1) - g(i, j + 1));
    Some(a + fy * (b - a))
}

/// Where the ray of pixel `(u, v)` meets the plane z = 0 of T.
fn plane_hit(camera: &Camera, pose: &Isometry3<f64>, u: f64, v: f64) -> Option<Vector2<f64>> {
    let m = camera.intrinsics.pixel_to_normalized(Vector2::new(u, v));
    let dir = pose.rotation * Vector3::new(m.x, m.y, 1.0);
    let o = pose.translation.vector;
    let s = -o.z / dir.z;
    (s > 0.0).then(|| (o + s * dir).xy())
}

fn grey_of(rgb: &RgbImage) -> GrayImage {
    let mut g = GrayImage::new(rgb.width(), rgb.height());
    for (d, p) in g.pixels_mut().zip(rgb.pixels()) {
        let [r, gg, b] = p.0.map(|v| v as u32);
        d.0[0] = ((2126 * r + 7152 * gg + 722 * b + 5000) / 10000) as u8;
    }
    g
}

/// At about one texel per pixel, from an oblique view, the rendered image is the
/// texture resampled through the camera model (pixel centres at integers, texel centres
/// as `TexturedPlane` places them): a few levels of the filters' difference on edges.
#[test]
fn the_rendered_plane_is_the_texture_through_the_camera() {
    let camera = camera();
    let Some(mut r) = common::renderer(&camera, &RenderSettings::default()) else {
        return;
    };
    let texture = image::open(common::root().join("assets/textures/cobbles.png"))
        .unwrap()
        .to_rgb8();
    let grey = grey_of(&texture);
    let width_m = 0.8;
    let scene = Scene {
        light: flat_light(),
        textures: vec![TexturedPlane::centred(Arc::new(texture), width_m)],
        ..Scene::empty()
    };
    let scene = r.upload(&scene).unwrap();
    // 800 texels over 0.8 m: 1 mm texels; at 0.46 m a pixel spans 1 mm of the plane.
    let pose = look_at(
        &Point3::new(0.05, -0.04, -0.46),
        &Point3::new(0.02, 0.01, 0.0),
        &Vector3::new(0.0, -1.0, 0.0),
    )
    .unwrap();
    let image = r.render(&scene, &pose).unwrap().clone();
    let (mut sum, mut n, mut worst) = (0.0, 0, 0.0f64);
    for v in (0..480).step_by(3) {
        for u in (0..640).step_by(3) {
            let Some(hit) = plane_hit(&camera, &pose, u as f64, v as f64) else {
                continue;
            };
            let Some(expected) = bilinear(&grey, width_m, hit.x, hit.y) else {
                continue;
            };
            let d = (image.get_pixel(u, v).0[0] as f64 - expected).abs();
            sum += d;
            worst = worst.max(d);
            n += 1;
        }
    }
    let mean = sum / n as f64;
    eprintln!("{n} pixels: mean |rendered − resampled| = {mean:.2} levels, worst {worst:.0}");
    assert!(n > 20_000, "{n}");
    assert!(mean < 3.0, "mean difference {mean:.2} levels");
}

/// A one-texel checkerboard minified eightfold averages to its mean grey through the
/// mipmaps, in front and at a grazing 70°, where point sampling would alias it into
/// a pattern of black and white pixels.
#[test]
fn a_minified_texture_is_averaged_not_aliased() {
    let camera = camera();
    let Some(mut r) = common::renderer(&camera, &RenderSettings::default()) else {
        return;
    };
    let n = 2048;
    let checker = RgbImage::from_fn(n, n, |x, y| {
        let v = if (x + y) % 2 == 0 { 40 } else { 220 };
        Rgb([v, v, v])
    });
    let width_m = 2.0;
    let scene = Scene {
        light: flat_light(),
        textures: vec![TexturedPlane::centred(Arc::new(checker), width_m)],
        ..Scene::empty()
    };
    let scene = r.upload(&scene).unwrap();
    // 1024 texels per metre; at 3.6 m a pixel spans 7.9 mm: 8 texels.
    for (name, eye) in [
        ("frontal", [0.0, 0.0, -3.6]),
        ("grazing", [0.0, 3.4, -1.24]),
    ] {
        let pose = look_at(
            &Point3::from(eye),
            &Point3::origin(),
            &Vector3::new(0.0, -1.0, 0.0),
        )
        .unwrap();
        let image = r.render(&scene, &pose).unwrap();
        let mut values = Vec::new();
        // The plane's image is 88 px tall at 70°.
        for v in 222..252 {
            for u in 280..360 {
                values.push(image.get_pixel(u, v).0[0] as f64);
            }
        }
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        let sd =
            (values.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / values.len() as f64).sqrt();
        eprintln!("{name}: mean {mean:.1}, σ {sd:.2} levels");
        assert!((mean - 130.0).abs() < 6.0, "{name}: mean {mean}");
        assert!(sd < 6.0, "{name}: σ {sd} levels (aliasing)");
    }
}

/// The specular highlight brightens the plane where the light's mirror direction
/// meets the eye, and the gain scales the texture.
#[test]
fn highlight_and_gain_change_the_image() {
    let camera = camera();
    let Some(mut r) = common::renderer(&camera, &RenderSettings::default()) else {
        return;
    };
    let grey = RgbImage::from_pixel(64, 64, Rgb([100, 100, 100]));
    let mut plane = TexturedPlane::centred(Arc::new(grey), 1.0);
    let pose = Isometry3::translation(0.0, 0.0, -1.0);
    let light = Light {
        direction: Vector3::z(),
        ambient: 1.0,
        diffuse: 0.0,
    };
    let matte = Scene {
        light,
        textures: vec![plane.clone()],
        ..Scene::empty()
    };
    let mut gpu = r.upload(&matte).unwrap();
    let centre = |img: &GrayImage| img.get_pixel(323, 237).0[0] as f64;
    let plain = centre(r.render(&gpu, &pose).unwrap());
    assert!((plain - 100.0).abs() <= 1.0, "{plain}");
    assert!(gpu.set_texture_gain(0, 0.5));
    assert!(!gpu.set_texture_gain(1, 0.5));
    let dimmed = centre(r.render(&gpu, &pose).unwrap());
    assert!((dimmed - 50.0).abs() <= 1.0, "{dimmed}");
    plane.specular = 0.5;
    plane.shininess = 20.0;
    let shiny = Scene {
        light,
        textures: vec![plane],
        ..Scene::empty()
    };
    let gpu = r.upload(&shiny).unwrap();
    let img = r.render(&gpu, &pose).unwrap();
    // Light along the optical axis: the highlight is centred on the principal point.
    let (at_centre, at_corner) = (centre(img), img.get_pixel(20, 20).0[0] as f64);
    assert!(at_centre > 200.0, "{at_centre}");
    assert!(at_corner < at_centre - 50.0, "{at_corner} vs {at_centre}");
}

/// `servocell render` draws the scenario's textured target where the camera model
/// puts its outline: the background outside, the poster's structure inside.
#[test]
fn a_textured_scenario_renders_inside_its_outline() {
    let (s, _) = Scenario::load_for_viewing(&fixture()).unwrap();
    let Some(_) = common::renderer(&s.camera, &RenderSettings::default()) else {
        return;
    };
    let (image, _) = render_view(&s, &s.target_from_goal, ViewKind::Camera, None, false).unwrap();
    let image = image.to_luma8();
    let corners: Vec<Vector2<f64>> = s
        .points
        .iter()
        .map(|p| {
            s.camera
                .project(&(s.target_from_goal.inverse() * p))
                .unwrap()
        })
        .collect();
    let (lo, hi) = (corners[0], corners[2]);
    let background = (0.25f64 * 255.0).round();
    let mut inside = Vec::new();
    for (u, v, p) in image.enumerate_pixels() {
        let (x, y) = (u as f64, v as f64);
        let value = p.0[0] as f64;
        if x < lo.x - 2.0 || x > hi.x + 2.0 || y < lo.y - 2.0 || y > hi.y + 2.0 {
            assert!((value - background).abs() <= 1.0, "({u}, {v}): {value}");
        } else if x > lo.x + 2.0 && x < hi.x - 2.0 && y > lo.y + 2.0 && y < hi.y - 2.0 {
            inside.push(value);
        }
    }
    let mean = inside.iter().sum::<f64>() / inside.len() as f64;
    let sd = (inside.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / inside.len() as f64).sqrt();
    eprintln!("inside the outline: mean {mean:.1}, σ {sd:.1} levels");
    assert!(sd > 30.0, "σ {sd}");
}

/// Pyramidal Lucas–Kanade against the renderer's ground truth: the corners of a
/// rendered view of the cobbles, tracked into a view after a random camera motion
/// (up to 5 mm and 0.5° per axis, a few control periods of the arm's motion at 60 Hz;
/// up to 10 px in the image), each seeded with its true motion off by up to 2 px per
/// axis (a planned motion's error), land where the exact camera model maps their plane
/// points: median error within 0.06 px, 95 % within 0.3 px, and at least 90 % of the
/// corners whose true position is 10 px or more inside the image kept. (The rendered
/// frames are not exact warps of each other: the texture's mipmap level blends with the
/// distance, which changes its fine grain; the tail of the errors comes from there.)
#[test]
fn klt_tracks_rendered_corners_to_their_true_motion() {
    use rand::{Rng, SeedableRng};
    use servocell::vision::corners::{detect_corners, CornerSettings};
    use servocell::vision::klt::{track, KltSettings, Pyramid};
    let camera = camera();
    let Some(mut r) = common::renderer(&camera, &RenderSettings::default()) else {
        return;
    };
    let texture = image::open(common::root().join("assets/textures/cobbles.png"))
        .unwrap()
        .to_rgb8();
    let width_m = 0.6;
    let scene = Scene {
        light: flat_light(),
        textures: vec![TexturedPlane::centred(Arc::new(texture), width_m)],
        ..Scene::empty()
    };
    let scene = r.upload(&scene).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(18);
    let settings = KltSettings::default();
    let (mut sq, mut n, mut kept, mut total, mut worst) = (0.0, 0, 0, 0, 0.0f64);
    let mut errors = Vec::new();
    let mut losses = std::collections::BTreeMap::new();
    for trial in 0..6 {
        let eye = Point3::new(
            rng.random_range(-0.05..0.05),
            rng.random_range(-0.05..0.05),
            rng.random_range(-0.55..-0.4),
        );
        let a = look_at(&eye, &Point3::origin(), &Vector3::new(0.0, -1.0, 0.0)).unwrap();
        let mut jitter = || rng.random_range(-1.0..1.0);
        let motion = Isometry3::new(
            Vector3::new(jitter(), jitter(), jitter()) * 0.005,
            Vector3::new(jitter(), jitter(), jitter()) * 0.5f64.to_radians(),
        );
        let b = a * motion;
        let ia = r.render(&scene, &a).unwrap().clone();
        let ib = r.render(&scene, &b).unwrap().clone();
        let (pa, pb) = (Pyramid::new(&ia, 3), Pyramid::new(&ib, 3));
        let corners = detect_corners(&ia, &CornerSettings::default());
        assert!(
            corners.len() >= 40,
            "trial {trial}: {} corners",
            corners.len()
        );
        for c in &corners {
            let hit = plane_hit(&camera, &a, c.position.x, c.position.y).unwrap();
            let truth = camera
                .project(&(b.inverse() * Point3::new(hit.x, hit.y, 0.0)))
                .unwrap();
            let inside = truth.x >= 10.0
                && truth.y >= 10.0
                && truth.x <= camera.width as f64 - 11.0
                && truth.y <= camera.height as f64 - 11.0;
            if !inside {
                continue;
            }
            total += 1;
            let guess =
                truth + Vector2::new(rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0));
            let tracked = track(&pa, &pb, c.position, guess, &settings);
            if let Err(l) = &tracked {
                let reason = format!("{l:?}");
                *losses
                    .entry(reason.split('(').next().unwrap().to_owned())
                    .or_insert(0) += 1;
            }
            if let Ok(t) = tracked {
                let e = (t.position - truth).norm();
                errors.push(e);
                sq += e * e;
                n += 1;
                kept += 1;
                worst = worst.max(e);
            }
        }
    }
    let rms = (sq / n as f64).sqrt();
    errors.sort_by(f64::total_cmp);
    let p95 = errors[(0.95 * errors.len() as f64) as usize];
    eprintln!(
        "95th percentile {p95:.3} px, median {:.3} px; lost: {losses:?}",
        errors[errors.len() / 2]
    );
    eprintln!("{kept} of {total} corners kept: RMS {rms:.3} px, worst {worst:.3} px");
    assert!(
        errors[errors.len() / 2] < 0.06,
        "median {:.3} px",
        errors[errors.len() / 2]
    );
    assert!(p95 < 0.3, "95th percentile {p95:.3} px");
    assert!(kept as f64 >= 0.9 * total as f64, "{kept} of {total}");
}
