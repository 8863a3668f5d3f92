//! Triangle and line meshes in a model frame (f64; converted to f32 at upload): the
//! board rectangle, the lathe (solid of revolution) built from a profile, and line sets
//! (camera frusta of the world view).

use nalgebra::{Point3, Vector3};

/// How the indices are read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Topology {
    Triangles,
    Lines,
}

/// Vertices with normals, and indices.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    pub positions: Vec<Point3<f64>>,
    pub normals: Vec<Vector3<f64>>,
    pub indices: Vec<u32>,
    pub topology: Topology,
}

/// Why a profile cannot be turned into a lathe mesh.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ProfileError(pub String);

impl Mesh {
    /// The rectangle `[x0, x1] × [y0, y1]` in the plane z = 0, normal −z (towards a
    /// camera that looks along +z, thesis §6.1.1).
    pub fn rectangle(x0: f64, x1: f64, y0: f64, y1: f64) -> Mesh {
        let n = -Vector3::z();
        Mesh {
            positions: vec![
                Point3::new(x0, y0, 0.0),
                Point3::new(x1, y0, 0.0),
                Point3::new(x1, y1, 0.0),
                Point3::new(x0, y1, 0.0),
            ],
            normals: vec![n; 4],
            indices: vec![0, 1, 2, 0, 2, 3],
            topology: Topology::Triangles,
        }
    }

    /// A solid of revolution about the z axis: the profile `[(r, z), …]` (r ≥ 0, in
    /// order along the outline) swept through `segments` azimuth steps. Every profile
    /// segment gets its own rings of vertices, so a corner of the profile (a base meeting
    /// the wall) stays sharp; around the axis the normals are smooth. A profile point with
    /// r = 0 closes the solid there (a base or a lid).
    ///
    /// The chord error of the facets is `r (1 − cos(π/segments))`: 7.5·10⁻⁵ r at 256.
    pub fn lathe(profile: &[[f64; 2]], segments: u32) -> Result<Mesh, ProfileError> {
        if profile.len() < 2 {
            return Err(ProfileError(format!(
                "a profile needs at least 2 points (r, z), got {}",
                profile.len()
            )));
        }
        if segments < 3 {
            return Err(ProfileError(format!("at least 3 segments, got {segments}")));
        }
        for (i, p) in profile.iter().enumerate() {
            if !(p[0].is_finite() && p[1].is_finite()) || p[0] < 0.0 {
                return Err(ProfileError(format!(
                    "point {i} = [{}, {}]: r must be finite and ≥ 0, z finite",
                    p[0], p[1]
                )));
            }
        }
        let mut mesh = Mesh {
            positions: Vec::new(),
            normals: Vec::new(),
            indices: Vec::new(),
            topology: Topology::Triangles,
        };
        let ring = segments as usize + 1;
        for (i, w) in profile.windows(2).enumerate() {
            let (dr, dz) = (w[1][0] - w[0][0], w[1][1] - w[0][1]);
            let len = (dr * dr + dz * dz).sqrt();
            if len == 0.0 {
                return Err(ProfileError(format!("points {i} and {} coincide", i + 1)));
            }
            // In the (r, z) half-plane, the normal on the right of the direction of travel.
            let (nr, nz) = (dz / len, -dr / len);
            let base = mesh.positions.len() as u32;
            for p in w {
                for s in 0..ring {
                    let phi = 2.0 * std::f64::consts::PI * s as f64 / segments as f64;
                    let (sn, cs) = phi.sin_cos();
                    mesh.positions.push(Point3::new(p[0] * cs, p[0] * sn, p[1]));
                    mesh.normals.push(Vector3::new(nr * cs, nr * sn, nz));
                }
            }
            for s in 0..segments {
                let a = base + s;
                let b = base + s + 1;
                let c = base + ring as u32 + s;
                let d = base + ring as u32 + s + 1;
                mesh.indices.extend_from_slice(&[a, b, d, a, d, c]);
            }
        }
        Ok(mesh)
    }

    /// A set of line segments (normals unused).
    /// A sphere of `radius` about the origin (a lathe of a half circle, `segments`
    /// around, `segments / 2` from pole to pole).
    pub fn sphere(radius: f64, segments: u32) -> Mesh {
        let n = (segments / 2).max(4);
        let profile: Vec<[f64; 2]> = (0..=n)
            .map(|i| {
                let a = std::f64::consts::PI * i as f64 / n as f64;
                [radius * a.sin(), -radius * a.cos()]
            })
            .collect();
        Mesh::lathe(&profile, segments.max(8)).expect("a half circle is a valid profile")
    }

    pub fn lines(segments: &[(Point3<f64>, Point3<f64>)]) -> Mesh {
        let mut positions = Vec::with_capacity(2 * segments.len());
        for (a, b) in segments {
            positions.push(*a);
            positions.push(*b);
        }
        Mesh {
            normals: vec![Vector3::z(); positions.len()],
            indices: (0..positions.len() as u32).collect(),
            positions,
            topology: Topology::Lines,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lathe_vertices_lie_on_the_surface_with_outward_normals() {
        let profile = [
            [0.0, 0.0],
            [0.04, 0.0],
            [0.05, 0.06],
            [0.03, 0.12],
            [0.015, 0.16],
        ];
        let m = Mesh::lathe(&profile, 64).unwrap();
        assert_eq!(m.indices.len(), 4 * 64 * 6);
        for (p, n) in m.positions.iter().zip(&m.normals) {
            let r = (p.x * p.x + p.y * p.y).sqrt();
            // Each vertex is at one of the profile's (r, z).
            assert!(profile
                .iter()
                .any(|q| (q[0] - r).abs() < 1e-12 && (q[1] - p.z).abs() < 1e-12));
            assert!((n.norm() - 1.0).abs() < 1e-12);
            // Outward (away from the axis) on the wall; down at the base.
            if p.z > 0.0 && r > 0.0 {
                assert!(n.x * p.x + n.y * p.y > 0.0);
            }
        }
        // The base segment points down.
        assert!(m.normals[0].z < -0.99);
    }

    #[test]
    fn bad_profiles_are_refused() {
        assert!(Mesh::lathe(&[[0.1, 0.0]], 32).is_err());
        assert!(Mesh::lathe(&[[0.1, 0.0], [0.1, 0.0]], 32).is_err());
        assert!(Mesh::lathe(&[[-0.1, 0.0], [0.1, 0.1]], 32).is_err());
        assert!(Mesh::lathe(&[[0.1, 0.0], [0.1, f64::NAN]], 32).is_err());
    }
}
