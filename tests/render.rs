//! The renderer against the camera model: dot centroids against the analytic centres,
//! the silhouette of a circle and the bands of a solid of revolution against their
//! analytic conics. These run on whichever backend exists (GL through EGL on a fresh
//! machine) and fail when there is none, unless `SERVOCELL_ALLOW_NO_GPU=1`.

mod common;

use image::GrayImage;
use nalgebra::{Isometry3, Point3, Vector2, Vector3};
use servocell::geometry::conic::{centre as conic_centre, circle_image, normal, sampson};
use servocell::geometry::{Camera, Intrinsics, PlumbBob};
use servocell::render::world::look_at;
use servocell::render::{BackendChoice, Board, Dot, Lathe, Light, RenderSettings, Renderer, Scene};

fn k61() -> Camera {
    Camera::vga(Intrinsics::THESIS_6_1)
}

fn k65() -> Camera {
    Camera::vga(Intrinsics::THESIS_6_5)
}

/// A renderer on any backend, or a skip (see `common::renderer`).
fn renderer(camera: &Camera, settings: RenderSettings) -> Option<Renderer> {
    common::renderer(camera, &settings)
}

/// Uniform shading, so that intensity measures coverage.
fn flat_light() -> Light {
    Light {
        direction: Vector3::z(),
        ambient: 1.0,
        diffuse: 0.0,
    }
}

fn pose_looking_at(eye: [f64; 3], at: [f64; 3], roll_up: [f64; 3]) -> Isometry3<f64> {
    look_at(
        &Point3::from(eye),
        &Point3::from(at),
        &Vector3::from(roll_up),
    )
    .unwrap()
}

/// Darkness weight `(I_board − I)`, intensity-weighted centroid within `radius` of `c`.
fn centroid(img: &GrayImage, c: Vector2<f64>, radius: f64, board: f64) -> Vector2<f64> {
    let (mut s, mut sx, mut sy) = (0.0, 0.0, 0.0);
    let r = radius.ceil() as i64;
    for v in (c.y.round() as i64 - r)..=(c.y.round() as i64 + r) {
        for u in (c.x.round() as i64 - r)..=(c.x.round() as i64 + r) {
            let w = board - img.get_pixel(u as u32, v as u32).0[0] as f64;
            s += w;
            sx += w * u as f64;
            sy += w * v as f64;
        }
    }
    Vector2::new(sx / s, sy / s)
}

/// Render a 4×4 grid of dots from `poses` and compare each dot's centroid with the
/// centre of its analytic image (bias-corrected) and report the raw bias.
fn dot_centroids(camera: Camera, spacing: f64, radius: f64, poses: &[Isometry3<f64>]) {
    let Some(mut r) = renderer(&camera, RenderSettings::default()) else {
        return;
    };
    let pts: Vec<Point3<f64>> = (0..16)
        .map(|i| {
            Point3::new(
                ((i % 4) as f64 - 1.5) * spacing,
                ((i / 4) as f64 - 1.5) * spacing,
                0.0,
            )
        })
        .collect();
    let mut scene = Scene::empty();
    scene.boards = vec![Board::around(&pts, radius, spacing)];
    scene.light = flat_light();
    let board_level = (0.9f64 * 255.0).round();
    let scene = r.upload(&scene).unwrap();
    let (mut errs, mut biases) = (Vec::new(), Vec::new());
    for pose in poses {
        let img = r.render(&scene, pose).unwrap().clone();
        let camera_from_target = pose.inverse();
        for p in &pts {
            let conic = circle_image(
                &camera.intrinsics.matrix(),
                &camera_from_target,
                &Vector3::new(p.x, p.y, 0.0),
                radius,
            )
            .unwrap();
            let centre = conic_centre(&conic).unwrap();
            let projected = camera.project(&(camera_from_target * p)).unwrap();
            // Window: the dot's image extent + 3 px (from the projected rim).
            let extent = (0..32)
                .map(|i| {
                    let a = i as f64 * std::f64::consts::TAU / 32.0;
                    let q = camera_from_target
                        * Point3::new(p.x + radius * a.cos(), p.y + radius * a.sin(), 0.0);
                    (camera.project(&q).unwrap() - centre).norm()
                })
                .fold(0.0, f64::max);
            let win = extent + 3.0;
            assert!(
                camera.border_margin(centre) > win + 1.0,
                "dot out of view: {centre}"
            );
            let got = centroid(&img, centre, win, board_level);
            if (got - centre).norm() > 0.1 {
                eprintln!("dot at {p} seen at {centre}: centroid {got}, window {win:.1} px");
            }
            errs.push((got - centre).norm());
            biases.push((centre - projected).norm());
        }
    }
    let mean = errs.iter().sum::<f64>() / errs.len() as f64;
    let max = errs.iter().copied().fold(0.0, f64::max);
    let bias_max = biases.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "{} dots: centroid error mean {mean:.4} px, max {max:.4} px; perspective bias of the disc centroid (corrected) up to {bias_max:.3} px",
        errs.len()
    );
    assert!(mean < 0.05, "mean centroid error {mean} px");
    assert!(max < 0.1, "max centroid error {max} px");
}

#[test]
fn dot_centroids_match_the_camera_model_k61() {
    let poses = [
        pose_looking_at([0.0, 0.0, -0.9], [0.0, 0.0, 0.0], [0.0, -1.0, 0.0]),
        pose_looking_at([0.35, -0.25, -0.7], [0.02, 0.01, 0.0], [0.3, -1.0, 0.0]),
        // Strong perspective: 60° from the normal, close.
        pose_looking_at([0.62, 0.1, -0.36], [0.0, 0.0, 0.0], [0.0, -1.0, -0.2]),
        pose_looking_at([-0.45, 0.45, -0.3], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
    ];
    dot_centroids(k61(), 0.09, 0.012, &poses);
}

#[test]
fn dot_centroids_match_the_camera_model_k65() {
    let poses = [
        pose_looking_at([0.0, 0.0, -0.8], [0.0, 0.0, 0.0], [0.0, -1.0, 0.0]),
        pose_looking_at([0.3, -0.2, -0.6], [0.0, 0.0, 0.0], [0.2, -1.0, 0.0]),
        pose_looking_at([0.55, 0.05, -0.33], [0.0, 0.0, 0.0], [0.0, -1.0, -0.3]),
        pose_looking_at([-0.35, 0.4, -0.25], [0.0, 0.0, 0.0], [1.0, 0.2, 0.0]),
    ];
    // The 0.09 m square of §6.2 scale: dots 3 mm.
    dot_centroids(k65(), 0.03, 0.004, &poses);
}

/// Edge points of the coverage ramp: for pixels of partial coverage `w`, the edge lies
/// `w − ½` px beyond the pixel centre along the outward normal (box filter of width one
/// pixel across the edge). Returns the distances of these points to `conic`.
fn edge_distances(
    img: &GrayImage,
    conic: &nalgebra::Matrix3<f64>,
    inside_level: f64,
    outside_level: f64,
    near: f64,
    mask: Option<&dyn Fn(u32, u32) -> bool>,
) -> Vec<f64> {
    let mut out = Vec::new();
    for (u, v, px) in img.enumerate_pixels() {
        if let Some(m) = mask {
            if !m(u, v) {
                continue;
            }
        }
        let p = Vector2::new(u as f64, v as f64);
        if sampson(conic, &p).abs() > near {
            continue;
        }
        let w = (px.0[0] as f64 - outside_level) / (inside_level - outside_level);
        if !(0.06..=0.94).contains(&w) {
            continue;
        }
        // Outward: the side where the conic's f has the sign it has outside the disc.
        let n = normal(conic, &p);
        let centre = conic_centre(conic).unwrap();
        let n = if n.dot(&(p - centre)) >= 0.0 { n } else { -n };
        let e = p + n * (w - 0.5);
        out.push(sampson(conic, &e).abs());
    }
    out
}

#[test]
fn circle_silhouette_matches_the_projected_conic() {
    for camera in [k61(), k65()] {
        let Some(mut r) = renderer(&camera, RenderSettings::default()) else {
            return;
        };
        let radius = 0.08;
        let mut scene = Scene::empty();
        scene.light = flat_light();
        scene.boards = vec![Board {
            pose: Isometry3::identity(),
            min: Vector2::new(-0.2, -0.2),
            max: Vector2::new(0.2, 0.2),
            colour: [0.9; 3],
            dot_colour: [0.1; 3],
            dots: vec![Dot {
                centre: Vector2::new(0.01, -0.02),
                radius,
            }],
            marker: None,
            marker_colour: [0.0; 3],
        }];
        let scene = r.upload(&scene).unwrap();
        let far = camera.intrinsics.fx > 1000.0;
        let s = if far { 2.0 } else { 1.0 };
        for eye in [[0.0, 0.0, -0.6], [0.4, -0.2, -0.35], [-0.3, 0.25, -0.3]] {
            let pose = pose_looking_at(
                [eye[0] * s, eye[1] * s, eye[2] * s],
                [0.0, 0.0, 0.0],
                [0.1, -1.0, 0.0],
            );
            let img = r.render(&scene, &pose).unwrap();
            let conic = circle_image(
                &camera.intrinsics.matrix(),
                &pose.inverse(),
                &Vector3::new(0.01, -0.02, 0.0),
                radius,
            )
            .unwrap();
            let d = edge_distances(img, &conic, 0.1 * 255.0, 0.9 * 255.0, 2.0, None);
            let mean = d.iter().sum::<f64>() / d.len() as f64;
            let max = d.iter().copied().fold(0.0, f64::max);
            eprintln!(
                "silhouette: {} edge points, mean distance {mean:.4} px, max {max:.4} px",
                d.len()
            );
            assert!(d.len() > 100, "too few edge points: {}", d.len());
            assert!(mean < 0.1, "mean distance to the conic {mean} px");
        }
    }
}

#[test]
fn lathe_bands_lie_on_the_conics_of_their_circles() {
    let camera = k61();
    let Some(mut r) = renderer(&camera, RenderSettings::default()) else {
        return;
    };
    for segments in [256, 24] {
        lathe_bands_on_their_conics(&mut r, &camera, segments);
    }
}

/// The bands of a lathe tessellated with `segments` azimuth steps, seen from three
/// viewpoints: their edges, read off single pixels, against the conics of their circles.
fn lathe_bands_on_their_conics(r: &mut Renderer, camera: &Camera, segments: u32) {
    let mut lathe = Lathe::example_bottle();
    lathe.segments = segments;
    lathe.mark = None;
    lathe.colour = [0.9; 3];
    lathe.band_colour = [0.1; 3];
    let bands = lathe.bands.clone();
    let mut scene = Scene::coaxial(lathe.clone());
    scene.light = flat_light();
    let gpu_scene = r.upload(&scene).unwrap();
    let mut plain = scene.clone();
    plain.lathe.as_mut().unwrap().bands.clear();
    let plain = r.upload(&plain).unwrap();
    let body = (0.9f64 * 255.0).round() as u8;
    for eye in [[-0.2, 0.3, 0.35], [0.4, 0.05, 0.1], [0.3, 0.3, 0.25]] {
        // The bottle's axis is z of T: look at its middle from a tilted viewpoint.
        let pose = pose_looking_at(eye, [0.0, 0.0, 0.09], [0.0, 0.0, -1.0]);
        // Interior of the body (away from its silhouette): the same view without bands
        // is the body's level over the pixel and its 5×5 neighbourhood.
        let bare = r.render(&plain, &pose).unwrap().clone();
        let interior = |u: u32, v: u32| {
            (u.saturating_sub(2)..=(u + 2).min(bare.width() - 1)).all(|x| {
                (v.saturating_sub(2)..=(v + 2).min(bare.height() - 1))
                    .all(|y| bare.get_pixel(x, y).0[0].abs_diff(body) <= 1)
            })
        };
        let img = r.render(&gpu_scene, &pose).unwrap().clone();
        let mut all = Vec::new();
        for b in &bands {
            let conics: Vec<_> = [b.height - b.half_width, b.height + b.half_width]
                .iter()
                .map(|&z| {
                    let rad = lathe.radius_at(z).unwrap();
                    // The circle lies in the plane z of T.
                    circle_image(
                        &camera.intrinsics.matrix(),
                        &pose.inverse(),
                        &Vector3::new(0.0, 0.0, z),
                        rad,
                    )
                    .unwrap()
                })
                .collect();
            for (u, v, px) in img.enumerate_pixels() {
                if !interior(u, v) {
                    continue;
                }
                let w = (px.0[0] as f64 - 0.9 * 255.0) / (0.1 * 255.0 - 0.9 * 255.0);
                if !(0.06..=0.94).contains(&w) {
                    continue;
                }
                let p = Vector2::new(u as f64, v as f64);
                let d: Vec<f64> = conics.iter().map(|c| sampson(c, &p).abs()).collect();
                let (near, far) = if d[0] < d[1] { (0, 1) } else { (1, 0) };
                // Only where the band is wide enough on the image for its two edges to be
                // told apart (not near the limb, where it is foreshortened).
                if d[near] > 1.5 || d[far] < 2.5 {
                    continue;
                }
                // Outward from the band: away from the other edge.
                let c = &conics[near];
                let n = normal(c, &p);
                let towards_other = sampson(&conics[far], &(p + n * 0.1)).abs() < d[far];
                let n = if towards_other { -n } else { n };
                all.push(sampson(c, &(p + n * (w - 0.5))).abs());
            }
        }
        let mean = all.iter().sum::<f64>() / all.len() as f64;
        let max = all.iter().copied().fold(0.0, f64::max);
        eprintln!(
            "lathe bands, {segments} segments: {} edge points, mean distance {mean:.4} px, max {max:.4} px",
            all.len()
        );
        assert!(all.len() > 100, "too few band edge points: {}", all.len());
        let mut sorted = all.clone();
        sorted.sort_by(f64::total_cmp);
        let median = sorted[sorted.len() / 2];
        // A level of an 8-bit image with these colours is 1/204 of the ramp: edge points
        // read off single pixels carry up to ±0.0025 px of rounding. Were the facets'
        // own points painted (chords 0.2 px inside the circle at 24 segments), or their
        // one-pixel differences taken as the gradient, the median would be above it.
        assert!(
            median < 0.0025,
            "{segments} segments: median distance of band edges to their conics {median} px"
        );
        assert!(
            mean < 0.01,
            "{segments} segments: mean distance of band edges to their conics {mean} px"
        );
    }
}

#[test]
fn reference_mark_is_drawn_where_it_projects() {
    let camera = k61();
    let Some(mut r) = renderer(&camera, RenderSettings::default()) else {
        return;
    };
    let lathe = Lathe::example_bottle();
    let p = lathe.mark.unwrap().from;
    let scene = r.upload(&Scene::coaxial(lathe)).unwrap();
    // Looking at the mark's side of the bottle.
    let pose = pose_looking_at([0.4, 0.05, -0.1], [0.0, 0.0, 0.08], [0.0, 0.0, -1.0]);
    let img = r.render_rgb(&scene, &pose).unwrap();
    let px = camera.project(&(pose.inverse() * p)).unwrap();
    let c = img.get_pixel(px.x.round() as u32, px.y.round() as u32).0;
    assert!(
        c[0] as u32 > 2 * c[1] as u32 + 20,
        "mark pixel {c:?} is not red"
    );
    // The background is plain, the body is lit.
    assert_eq!(img.get_pixel(2, 2).0, [64, 64, 64]);
}

#[test]
fn distortion_moves_dots_where_the_lens_model_puts_them() {
    let mut camera = k61();
    camera.distortion = Some(PlumbBob {
        c1: -0.3,
        c2: 0.1,
        c3: 0.0,
        p1: 0.001,
        p2: -0.001,
    });
    let Some(mut r) = renderer(&camera, RenderSettings::default()) else {
        return;
    };
    let pts: Vec<Point3<f64>> = (0..9)
        .map(|i| {
            Point3::new(
                ((i % 3) as f64 - 1.0) * 0.25,
                ((i / 3) as f64 - 1.0) * 0.2,
                0.0,
            )
        })
        .collect();
    let mut scene = Scene::planar(&pts, 0.006);
    scene.light = flat_light();
    let scene = r.upload(&scene).unwrap();
    let pose = pose_looking_at([0.0, 0.0, -0.7], [0.0, 0.0, 0.0], [0.0, -1.0, 0.0]);
    let img = r.render(&scene, &pose).unwrap().clone();
    let mut worst: f64 = 0.0;
    let mut moved: f64 = 0.0;
    for p in &pts {
        let q = pose.inverse() * p;
        let want = camera.project(&q).unwrap();
        let ideal = camera
            .intrinsics
            .normalized_to_pixel(Vector2::new(q.x / q.z, q.y / q.z));
        let got = centroid(&img, want, 8.0, (0.9f64 * 255.0).round());
        worst = worst.max((got - want).norm());
        moved = moved.max((ideal - want).norm());
    }
    eprintln!("distorted dots: worst centroid offset {worst:.3} px; distortion moves them up to {moved:.1} px");
    assert!(moved > 10.0, "the test lens must bend visibly");
    // Bilinear resampling and the unmodelled distortion of the disc shape bound this.
    assert!(worst < 0.3, "distorted dot {worst} px from the lens model");
}

#[test]
fn noise_is_seeded_and_zero_mean() {
    let camera = k61();
    let settings = RenderSettings {
        noise_levels: 4.0,
        seed: 3,
        ..Default::default()
    };
    let Some(mut a) = renderer(&camera, settings) else {
        return;
    };
    let mut b = Renderer::new(&camera, &settings).unwrap();
    let mut clean = Renderer::new(&camera, &RenderSettings::default()).unwrap();
    let scene = Scene::planar(&[Point3::new(0.0, 0.0, 0.0)], 0.01);
    let (sa, sb, sc) = (
        a.upload(&scene).unwrap(),
        b.upload(&scene).unwrap(),
        clean.upload(&scene).unwrap(),
    );
    let pose = pose_looking_at([0.0, 0.0, -0.5], [0.0, 0.0, 0.0], [0.0, -1.0, 0.0]);
    let ia = a.render(&sa, &pose).unwrap().clone();
    let ib = b.render(&sb, &pose).unwrap().clone();
    let ic = clean.render(&sc, &pose).unwrap().clone();
    assert_eq!(ia, ib, "same seed, same noise");
    let diffs: Vec<f64> = ia
        .as_raw()
        .iter()
        .zip(ic.as_raw())
        .map(|(x, y)| *x as f64 - *y as f64)
        .collect();
    let mean = diffs.iter().sum::<f64>() / diffs.len() as f64;
    let sd =
        (diffs.iter().map(|d| (d - mean) * (d - mean)).sum::<f64>() / diffs.len() as f64).sqrt();
    eprintln!("noise: mean {mean:.3}, sd {sd:.3} levels");
    assert!(mean.abs() < 0.05 && (sd - 4.0).abs() < 0.2);
}

#[test]
fn vulkan_when_present() {
    let settings = RenderSettings {
        backend: BackendChoice::Vulkan,
        ..Default::default()
    };
    match Renderer::new(&k61(), &settings) {
        Err(e) => eprintln!("SKIPPED: no Vulkan adapter on this machine: {e}"),
        Ok(mut r) => {
            assert_eq!(r.info().backend, "vulkan");
            let scene = r.upload(&Scene::planar(&[Point3::origin()], 0.02)).unwrap();
            let pose = pose_looking_at([0.0, 0.0, -0.5], [0.0, 0.0, 0.0], [0.0, -1.0, 0.0]);
            let img = r.render(&scene, &pose).unwrap();
            let c = k61().project(&(pose.inverse() * Point3::origin())).unwrap();
            assert!(img.get_pixel(c.x.round() as u32, c.y.round() as u32).0[0] < 40);
        }
    }
}

#[test]
fn gl_when_present() {
    let settings = RenderSettings {
        backend: BackendChoice::Gl,
        ..Default::default()
    };
    match Renderer::new(&k61(), &settings) {
        Err(e) => eprintln!("SKIPPED: no GL adapter on this machine: {e}"),
        Ok(r) => assert_eq!(r.info().backend, "gl"),
    }
}

/// A coaxial scenario is drawn as its solid of revolution: the upper circle is the edge
/// of the dark disc on the light lid (all around), the lower circle the lower edge of
/// the dark strip above the light lip (on its side facing the camera), and the
/// reference stripe runs along the radius to `P_r`.
#[test]
fn coaxial_scenarios_render_their_solid_of_revolution() {
    let path = common::root()
        .join("scenarios")
        .join("coaxial_rendered.toml");
    let s = servocell::scenario::Scenario::load(&path).unwrap();
    let target = s.coaxial.expect("a coaxial scenario");
    let settings = servocell::scenario::scenario_settings(&s, None).unwrap();
    let Some(mut r) = renderer(&s.camera, settings) else {
        return;
    };
    let scene = r.upload(&servocell::scenario::scenario_scene(&s)).unwrap();
    let pose = s.target_from_initial;
    let img = r.render_rgb(&scene, &pose).unwrap().clone();
    let camera_from_target = pose.inverse();
    let eye = pose.translation.vector;
    let colour = |p: Point3<f64>| {
        let px = s.camera.project(&(camera_from_target * p)).unwrap();
        img.get_pixel(px.x.round() as u32, px.y.round() as u32).0
    };
    let dark = |v: [u8; 3]| v.iter().all(|&c| c < 40);
    let light = |v: [u8; 3]| v.iter().all(|&c| c > 80);
    let [upper, lower] = target.circles;
    let mut checked = [0, 0];
    for k in 0..36 {
        let phi = k as f64 * std::f64::consts::TAU / 36.0;
        let (c, sn) = (phi.cos(), phi.sin());
        if (phi - target.reference_azimuth).rem_euclid(std::f64::consts::TAU) < 0.4
            || (target.reference_azimuth - phi).rem_euclid(std::f64::consts::TAU) < 0.4
        {
            continue;
        }
        // On the lid: dark 15 % of the radius inside the circle, light 15 % outside.
        let at = |f: f64| Point3::new(f * upper.radius * c, f * upper.radius * sn, upper.height);
        let (inside, outside) = (colour(at(0.85)), colour(at(1.15)));
        assert!(
            dark(inside),
            "lid at azimuth {k}0°: {inside:?} inside the circle"
        );
        assert!(
            light(outside),
            "lid at azimuth {k}0°: {outside:?} outside the circle"
        );
        checked[0] += 1;
        // The lower circle's side facing the camera: dark strip above, light lip below.
        let normal = Vector3::new(c, sn, 0.0);
        let on = lower.point(phi);
        if normal.dot(&(eye - on.coords).normalize()) > 0.4 {
            let h = (upper.height - lower.height) / 40.0;
            let (above, below) = (
                colour(Point3::new(on.x, on.y, on.z + h)),
                colour(Point3::new(on.x * 1.01, on.y * 1.01, on.z - 2.0 * h)),
            );
            assert!(dark(above), "strip at azimuth {k}0°: {above:?}");
            assert!(light(below), "lip at azimuth {k}0°: {below:?}");
            checked[1] += 1;
        }
    }
    assert!(checked[0] > 30 && checked[1] >= 6, "{checked:?} samples");
    // Red along the stripe, halfway to P_r.
    let o = upper.centre();
    let mark = colour(o + (target.reference_point() - o) * 0.65);
    assert!(
        mark[0] > 60 && mark[0] as u32 > 4 * mark[1] as u32,
        "the stripe is {mark:?}, not the red mark"
    );
}

/// A non-planar target's solid (`[[target.boxes]]` of `sim_nonplanar.toml`, a cube with
/// dots on three faces): every dot of a face turned to the camera is drawn where its
/// centre projects, and the dots of faces turned away are hidden by the cube itself.
#[test]
fn the_dots_of_a_solid_are_drawn_on_its_faces_and_hidden_behind_it() {
    use servocell::vision::{DotDetector, DotSettings, Window};
    let s = common::load("sim_nonplanar.toml");
    let Some(mut r) = common::scenario_renderer(&s) else {
        return;
    };
    let mut scene = servocell::scenario::scenario_scene(&s);
    scene.light = flat_light(); // every face as bright: one threshold for all dots
    let gpu = r.upload(&scene).unwrap();
    // The goal view sees the three dotted faces; from the far corner (−x, −y, −z) the
    // cube hides them all, and from −x, +y, +z only the +y and +z faces are seen.
    let far = pose_looking_at([-0.45, -0.4, -0.5], [0.0; 3], [0.0, 0.0, 1.0]);
    let side = pose_looking_at([-0.5, 0.45, 0.4], [0.0; 3], [0.0, 0.0, 1.0]);
    for (pose, visible) in [
        (s.target_from_goal, (0..12).collect::<Vec<usize>>()),
        (far, vec![]),
        (side, (4..12).collect()),
    ] {
        let img = r.render(&gpu, &pose).unwrap().clone();
        let mut dots = Vec::new();
        DotDetector::new(DotSettings::default()).detect(&img, &Window::full(&img), &mut dots);
        dots.retain(|d| !d.at_image_border);
        let camera_from_target = pose.inverse();
        for j in 0..12 {
            let p = s
                .camera
                .project(&(camera_from_target * s.points[j]))
                .unwrap();
            let nearest = dots
                .iter()
                .map(|d| (d.centre - p).norm())
                .fold(f64::INFINITY, f64::min);
            if visible.contains(&j) {
                assert!(
                    nearest < 0.35,
                    "point {j}: nearest dot {nearest:.3} px away"
                );
            } else {
                assert!(
                    nearest > 3.0,
                    "hidden point {j} has a dot {nearest:.3} px away"
                );
            }
        }
        assert_eq!(
            dots.len(),
            visible.len(),
            "{:?}",
            dots.iter().map(|d| d.centre).collect::<Vec<_>>()
        );
    }
}

/// A frame drawn only in regions (no whole-frame clear: each region filled with the
/// background colour and the far depth, then drawn) has in its regions exactly the
/// pixels of the whole frame, over frames that move: regions on the dots, one across
/// the board's edge onto the background, two that overlap, one in the background only.
#[test]
fn regions_have_the_pixels_of_the_whole_frame() {
    use servocell::vision::Window;
    let camera = k61();
    let (Some(mut whole), Some(mut parts)) = (
        renderer(&camera, RenderSettings::default()),
        renderer(&camera, RenderSettings::default()),
    ) else {
        return;
    };
    let h = 0.1;
    let square = [
        Point3::new(-h, -h, 0.0),
        Point3::new(h, -h, 0.0),
        Point3::new(h, h, 0.0),
        Point3::new(-h, h, 0.0),
    ];
    let mut scene = Scene::planar(&square, 0.02);
    scene.background = [0.3, 0.45, 0.6];
    let (gw, gp) = (whole.upload(&scene).unwrap(), parts.upload(&scene).unwrap());
    let mut compared = 0usize;
    for i in 0..12 {
        let a = 0.15 * i as f64;
        let eye = [0.15 * a.cos(), 0.1 * a.sin(), -0.6 - 0.02 * i as f64];
        let pose = pose_looking_at(eye, [0.0; 3], [0.0, -1.0, 0.0]);
        let camera_from_target = pose.inverse();
        let mut windows: Vec<Window> = square
            .iter()
            .filter_map(|p| {
                let px = camera.project(&(camera_from_target * p))?;
                Window::around(px.x, px.y, 30.0, camera.width, camera.height)
            })
            .collect();
        assert_eq!(windows.len(), 4, "every dot in view");
        // Across the board's edge (the corner beyond the first dot), overlapping the
        // first window, and one in the background.
        let corner = camera
            .project(&(camera_from_target * Point3::new(-1.6 * h, -1.6 * h, 0.0)))
            .unwrap();
        windows
            .push(Window::around(corner.x, corner.y, 40.0, camera.width, camera.height).unwrap());
        windows.push(Window {
            x0: 0,
            y0: 0,
            x1: 24,
            y1: 16,
        });
        let full = whole.render(&gw, &pose).unwrap().clone();
        let img = parts
            .render_regions(&gp, &pose, &windows)
            .unwrap()
            .expect("regions drawn")
            .clone();
        for w in &windows {
            for y in w.y0..w.y1 {
                for x in w.x0..w.x1 {
                    assert_eq!(
                        img.get_pixel(x, y),
                        full.get_pixel(x, y),
                        "frame {i}, pixel ({x}, {y})"
                    );
                    compared += 1;
                }
            }
        }
        // The background region holds the background's level.
        let bg = img.get_pixel(2, 2).0[0];
        assert!((bg as f64 - 255.0 * (0.2126 * 0.3 + 0.7152 * 0.45 + 0.0722 * 0.6)).abs() < 1.5);
    }
    assert!(compared > 12 * 4 * 3000);
}
