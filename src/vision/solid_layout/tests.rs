use super::*;
use crate::geometry::Intrinsics;
use nalgebra::{Translation3, UnitQuaternion};
use proptest::prelude::*;

fn camera() -> Camera {
    Camera::vga(Intrinsics::THESIS_6_1)
}

/// Twelve points, four on each of three faces of a 0.2 m cube (the shipped
/// `sim_nonplanar` layout).
fn cube_points() -> Vec<Point3<f64>> {
    [
        [0.100, -0.060, -0.050],
        [0.100, 0.055, -0.060],
        [0.100, 0.050, 0.060],
        [0.100, -0.045, 0.040],
        [-0.050, 0.100, -0.060],
        [-0.060, 0.100, 0.055],
        [0.060, 0.100, 0.050],
        [0.040, 0.100, -0.045],
        [-0.060, -0.050, 0.100],
        [0.055, -0.060, 0.100],
        [0.050, 0.060, 0.100],
        [-0.045, 0.040, 0.100],
    ]
    .iter()
    .map(|p| Point3::from(*p))
    .collect()
}

fn cube() -> Solid {
    Solid::new([([-0.1; 3], [0.1; 3])])
}

/// A camera at `eye` looking at the origin, rolled by `roll` about its optical axis.
fn look_at(eye: Vector3<f64>, roll: f64) -> Isometry3<f64> {
    let z = (-eye).normalize();
    let helper = if z.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let x = helper.cross(&z).normalize();
    let y = z.cross(&x);
    let r = nalgebra::Rotation3::from_basis_unchecked(&[x, y, z])
        * nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), roll);
    Isometry3::from_parts(
        Translation3::from(eye),
        UnitQuaternion::from_rotation_matrix(&r),
    )
}

/// The dots a camera at `target_from_camera` sees (`true_camera` projects them), in a
/// shuffled order, with the index of each point's dot.
fn dots_of(
    points: &[Point3<f64>],
    marker: usize,
    target_from_camera: &Isometry3<f64>,
    true_camera: &Camera,
    solid: Option<&Solid>,
    shuffle: u64,
) -> (Vec<Dot>, Vec<Option<usize>>) {
    let eye = Point3::from(target_from_camera.translation.vector);
    let mut seen: Vec<(usize, Vector2<f64>)> = points
        .iter()
        .enumerate()
        .filter(|(_, p)| !solid.is_some_and(|s| s.hides(&eye, p)))
        .filter_map(|(i, p)| {
            true_camera
                .project(&(target_from_camera.inverse() * p))
                .filter(|q| true_camera.contains(*q))
                .map(|q| (i, q))
        })
        .collect();
    // A deterministic shuffle.
    let mut state = shuffle | 1;
    for k in (1..seen.len()).rev() {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        seen.swap(k, (state >> 33) as usize % (k + 1));
    }
    let mut index = vec![None; points.len()];
    let dots = seen
        .iter()
        .enumerate()
        .map(|(j, (i, q))| {
            index[*i] = Some(j);
            Dot::at(*q, *i == marker)
        })
        .collect();
    (dots, index)
}

#[test]
fn labels_the_shipped_cube_from_its_corner_views() {
    let points = cube_points();
    let layout = SolidLayout::new(points.clone(), 0, camera(), Some(cube()));
    for (eye, roll) in [
        (Vector3::new(0.45, 0.35, 0.4), 0.3),
        (Vector3::new(0.6, 0.2, 0.3), 2.2),
        (Vector3::new(0.3, 0.5, 0.35), -1.4),
    ] {
        let pose = look_at(eye, roll);
        let (dots, index) = dots_of(&points, 0, &pose, &camera(), Some(&cube()), 7);
        assert_eq!(dots.len(), 12);
        let order = layout.order(&dots).unwrap();
        let want: Vec<usize> = index.iter().map(|i| i.unwrap()).collect();
        assert_eq!(order, want);
    }
}

#[test]
fn spurious_dots_and_a_wrong_focal_length_do_not_mislabel() {
    let points = cube_points();
    // The vision believes a focal length 25 % short and a principal point 15 px off.
    let mut believed = camera();
    believed.intrinsics.fx *= 0.75;
    believed.intrinsics.fy *= 0.75;
    believed.intrinsics.cx += 15.0;
    let layout = SolidLayout::new(points.clone(), 0, believed, Some(cube()));
    let pose = look_at(Vector3::new(0.5, 0.35, 0.3), 0.8);
    let (mut dots, index) = dots_of(&points, 0, &pose, &camera(), Some(&cube()), 3);
    // Spurious blobs: the corners of a face, a speck in the background.
    for q in [[100.0, 80.0], [520.0, 400.0], [330.0, 90.0]] {
        dots.push(Dot::at(Vector2::from(q), false));
    }
    let order = layout.order(&dots).unwrap();
    let want: Vec<usize> = index.iter().map(|i| i.unwrap()).collect();
    assert_eq!(order, want);
}

#[test]
fn hidden_points_are_reported_as_hidden() {
    let points = cube_points();
    let layout = SolidLayout::new(points.clone(), 0, camera(), Some(cube()));
    // Seen from +x, +z and a little −y: the +y face (points 4–7) is turned away.
    let pose = look_at(Vector3::new(0.5, -0.05, 0.45), 0.4);
    let (dots, index) = dots_of(&points, 0, &pose, &camera(), Some(&cube()), 5);
    assert_eq!(index.iter().filter(|i| i.is_none()).count(), 4);
    match layout.order(&dots) {
        Err(LabellingError::Hidden { points }) => assert_eq!(points, vec![4, 5, 6, 7]),
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_symmetric_layout_is_refused_not_guessed() {
    // The eight corners of a cube, with the marker at one of them: the view along the
    // cube's diagonal through the marker is symmetric under a 120° turn.
    let points: Vec<Point3<f64>> = (0..8)
        .map(|i| {
            Point3::new(
                if i & 1 == 0 { -0.1 } else { 0.1 },
                if i & 2 == 0 { -0.1 } else { 0.1 },
                if i & 4 == 0 { -0.1 } else { 0.1 },
            )
        })
        .collect();
    let layout = SolidLayout::new(points.clone(), 7, camera(), None);
    let pose = look_at(Vector3::new(0.4, 0.4, 0.4), 0.0);
    let (dots, _) = dots_of(&points, 7, &pose, &camera(), None, 1);
    assert!(
        matches!(layout.order(&dots), Err(LabellingError::Ambiguous { .. })),
        "{:?}",
        layout.order(&dots)
    );
}

#[test]
fn no_marker_or_two_markers_are_refused() {
    let points = cube_points();
    let layout = SolidLayout::new(points.clone(), 0, camera(), Some(cube()));
    let pose = look_at(Vector3::new(0.45, 0.35, 0.4), 0.3);
    let (mut dots, _) = dots_of(&points, 0, &pose, &camera(), Some(&cube()), 7);
    for d in dots.iter_mut() {
        d.marker = false;
    }
    assert_eq!(layout.order(&dots), Err(LabellingError::Markers(0)));
    dots[0].marker = true;
    dots[1].marker = true;
    assert_eq!(layout.order(&dots), Err(LabellingError::Markers(2)));
}

#[test]
fn dlt_recovers_a_camera_matrix() {
    let points = cube_points();
    let pose = look_at(Vector3::new(0.45, 0.35, 0.4), 0.3);
    let k = camera().intrinsics.matrix();
    let camera_from_target = pose.inverse();
    let pairs: Vec<(Point3<f64>, Vector2<f64>)> = points
        .iter()
        .map(|p| {
            let c = camera_from_target * p;
            let u = k * c.coords;
            (*p, Vector2::new(u.x / u.z, u.y / u.z))
        })
        .collect();
    let p = camera_matrix_dlt(&pairs).unwrap();
    for (x, u) in &pairs {
        let h = p * Vector4::new(x.x, x.y, x.z, 1.0);
        assert!((Vector2::new(h.x / h.z, h.y / h.z) - u).norm() < 1e-9);
    }
    // Coplanar points (one face) do not determine it.
    assert!(camera_matrix_dlt(&pairs[..4]).is_none());
    let face: Vec<_> = (0..8)
        .map(|i| {
            let x = Point3::new(0.1, -0.08 + 0.02 * i as f64, 0.05 * (i % 3) as f64);
            let c = camera_from_target * x;
            let u = k * c.coords;
            (x, Vector2::new(u.x / u.z, u.y / u.z))
        })
        .collect();
    assert!(camera_matrix_dlt(&face).is_none());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// Random views of the cube from the (+x, +y, +z) octant, random rolls: every view
    /// that sees all twelve points is labelled correctly.
    #[test]
    fn random_corner_views_are_labelled(
        dir in prop::array::uniform3(0.25f64..1.0),
        dist in 0.5f64..0.9,
        roll in -3.1f64..3.1,
        shuffle in any::<u64>(),
    ) {
        let points = cube_points();
        let layout = SolidLayout::new(points.clone(), 0, camera(), Some(cube()));
        let eye = Vector3::from(dir).normalize() * dist;
        let pose = look_at(eye, roll);
        let (dots, index) = dots_of(&points, 0, &pose, &camera(), Some(&cube()), shuffle);
        prop_assume!(dots.len() == 12);
        // Dots closer than 3 px apart cannot be told apart by any camera.
        let min_gap = dots.iter().enumerate().flat_map(|(i, a)| {
            dots[i + 1..].iter().map(move |b| (a.centre - b.centre).norm())
        }).fold(f64::INFINITY, f64::min);
        prop_assume!(min_gap > 3.0);
        let order = layout.order(&dots);
        let want: Vec<usize> = index.iter().map(|i| i.unwrap()).collect();
        prop_assert_eq!(order, Ok(want));
    }
}
