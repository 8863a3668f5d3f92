//! What the renderer draws, in the target frame T (metres, f64): a planar board with
//! dots, a solid of revolution with two painted circles and a reference mark (thesis
//! §5.1.1, Fig. 5.1), extra posed meshes (robot links, camera frusta), a directional
//! light and a plain background. Colours are linear RGB in `[0, 1]`.

use std::sync::Arc;

use image::RgbImage;
use nalgebra::{Isometry3, Point3, Vector2, Vector3};

use super::mesh::{Mesh, ProfileError};

/// Linear RGB in `[0, 1]`.
pub type Rgb = [f64; 3];

/// A directional light, Lambertian shading `ambient + diffuse · max(0, n · l)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Light {
    /// Direction the light travels, in T (need not be unit).
    pub direction: Vector3<f64>,
    pub ambient: f64,
    pub diffuse: f64,
}

impl Default for Light {
    /// Light travelling along +z of T: from the camera side onto a planar target.
    fn default() -> Self {
        Light {
            direction: Vector3::new(0.2, 0.3, 1.0),
            ambient: 0.35,
            diffuse: 0.65,
        }
    }
}

/// A filled disc of the board.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dot {
    /// Centre in the board plane (x, y of T), m.
    pub centre: Vector2<f64>,
    /// Radius, m.
    pub radius: f64,
}

/// A planar board carrying dots (the target points): in z = 0 of its own frame, placed
/// in T by `pose` (the identity for a planar target; a face of a solid for a
/// non-planar one). It is seen from the −z side of its frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Board {
    /// `target_from_board`.
    pub pose: Isometry3<f64>,
    /// Corners `(x0, y0)`, `(x1, y1)` of the board rectangle in the board's frame.
    pub min: Vector2<f64>,
    pub max: Vector2<f64>,
    pub colour: Rgb,
    pub dot_colour: Rgb,
    pub dots: Vec<Dot>,
    /// The dot painted in `marker_colour` instead of `dot_colour`: the vision's
    /// correspondence marker (`vision::correspondence`). Choose a colour of the same
    /// luminance as `dot_colour` so that every dot thresholds alike.
    pub marker: Option<usize>,
    pub marker_colour: Rgb,
}

/// The default marker colour: a dark red of the luminance of the default dots
/// (Rec. 709: 0.2126 · 0.21 + 0.0722 · 0.07 ≈ 0.05), with a red − green excess of 0.21.
pub const MARKER_COLOUR: Rgb = [0.21, 0.0, 0.07];

/// The most dots a board can carry (the shader's uniform array).
pub const MAX_DOTS: usize = 256;
/// The most bands a solid of revolution can carry.
pub const MAX_BANDS: usize = 8;

impl Board {
    /// A board carrying a dot of `radius` at each point (z of the points is ignored:
    /// planar targets lie in z = 0), with a border of `margin` around the dots.
    pub fn around(points: &[Point3<f64>], radius: f64, margin: f64) -> Board {
        let mut min = Vector2::repeat(f64::INFINITY);
        let mut max = Vector2::repeat(f64::NEG_INFINITY);
        for p in points {
            min = min.inf(&p.xy().coords);
            max = max.sup(&p.xy().coords);
        }
        let pad = Vector2::repeat(radius + margin);
        Board {
            pose: Isometry3::identity(),
            min: min - pad,
            max: max + pad,
            colour: [0.9, 0.9, 0.9],
            dot_colour: [0.05, 0.05, 0.05],
            marker: None,
            marker_colour: MARKER_COLOUR,
            dots: points
                .iter()
                .map(|p| Dot {
                    centre: p.xy().coords,
                    radius,
                })
                .collect(),
        }
    }

    /// The default dot radius of a point layout: 1/12 of the smallest distance between
    /// two points (0.033 m for the 0.4 m square of §6.1.1, 0.0075 m for the 0.09 m
    /// square of §6.2).
    pub fn default_radius(points: &[Point3<f64>]) -> f64 {
        let mut best = f64::INFINITY;
        for a in 0..points.len() {
            for b in a + 1..points.len() {
                best = best.min((points[a] - points[b]).norm());
            }
        }
        if best.is_finite() {
            best / 12.0
        } else {
            0.01
        }
    }

    pub fn mesh(&self) -> Mesh {
        Mesh::rectangle(self.min.x, self.max.x, self.min.y, self.max.y)
    }
}

/// A planar rectangle carrying an image (a natural target, thesis §6.2.3): in z = 0 of
/// its own frame, placed in T by `pose`, seen from the −z side of its frame. The image's
/// column axis runs along +x, its row axis along +y, and texel `(i, j)` of a `W × H`
/// image covers `min + ([i, i + 1]/W, [j, j + 1]/H) ⊙ (max − min)`. Its 8-bit values are
/// linear intensities, as the frames' (no sRGB decoding).
#[derive(Clone, PartialEq)]
pub struct TexturedPlane {
    /// `target_from_plane`.
    pub pose: Isometry3<f64>,
    pub min: Vector2<f64>,
    pub max: Vector2<f64>,
    pub image: Arc<RgbImage>,
    /// Multiplies the texture (an illumination change: `GpuScene::set_texture_gain`
    /// changes it between frames).
    pub gain: f64,
    /// Strength of the specular highlight of the light (Blinn–Phong; 0: matte).
    pub specular: f64,
    /// Its exponent (larger: a smaller highlight).
    pub shininess: f64,
}

impl std::fmt::Debug for TexturedPlane {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TexturedPlane")
            .field("pose", &self.pose)
            .field("min", &self.min)
            .field("max", &self.max)
            .field("image", &self.image.dimensions())
            .field("gain", &self.gain)
            .field("specular", &self.specular)
            .field("shininess", &self.shininess)
            .finish()
    }
}

impl TexturedPlane {
    /// `image` on the rectangle `[−w/2, w/2] × [−h/2, h/2]` of T's plane z = 0, `w` =
    /// `width_m` and `h` the width times the image's aspect ratio; matte, gain 1.
    pub fn centred(image: Arc<RgbImage>, width_m: f64) -> TexturedPlane {
        let (w, h) = image.dimensions();
        let half = Vector2::new(0.5 * width_m, 0.5 * width_m * h as f64 / w.max(1) as f64);
        TexturedPlane {
            pose: Isometry3::identity(),
            min: -half,
            max: half,
            image,
            gain: 1.0,
            specular: 0.0,
            shininess: 50.0,
        }
    }

    pub fn mesh(&self) -> Mesh {
        Mesh::rectangle(self.min.x, self.max.x, self.min.y, self.max.y)
    }
}

/// A band painted on a solid of revolution: the surface points with
/// `|z − height| ≤ half_width` and at most `max_radius` from the axis (infinite: a
/// strip around the lateral surface; finite: a disc on a flat cap at `height`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Band {
    pub height: f64,
    pub half_width: f64,
    pub max_radius: f64,
}

impl Band {
    /// A strip of the lateral surface, `|z − height| ≤ half_width`.
    pub fn strip(height: f64, half_width: f64) -> Band {
        Band {
            height,
            half_width,
            max_radius: f64::INFINITY,
        }
    }
}

/// The reference mark: the surface points within `radius` of the segment `from`–`to`
/// (a disc about a point when both ends coincide, a stripe otherwise).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mark {
    pub from: Point3<f64>,
    pub to: Point3<f64>,
    pub radius: f64,
}

impl Mark {
    /// A disc of `radius` about `centre`.
    pub fn disc(centre: Point3<f64>, radius: f64) -> Mark {
        Mark {
            from: centre,
            to: centre,
            radius,
        }
    }
}

/// A solid of revolution about the z axis of T (thesis §5.1.1): a lathe mesh from a
/// profile, two (or more) coaxial circles painted as high-contrast bands, and a
/// reference mark about a point `P_r` on one circle's plane.
#[derive(Debug, Clone, PartialEq)]
pub struct Lathe {
    /// `[(r, z), …]` in m.
    pub profile: Vec<[f64; 2]>,
    pub segments: u32,
    pub colour: Rgb,
    pub band_colour: Rgb,
    pub bands: Vec<Band>,
    /// The reference mark (on the surface), m.
    pub mark: Option<Mark>,
    pub mark_colour: Rgb,
}

impl Lathe {
    /// The radius of the surface at height `z` (linear along the profile); the first
    /// segment that spans `z` when several do (a vase's outer wall, for profiles that go
    /// up once).
    pub fn radius_at(&self, z: f64) -> Option<f64> {
        self.profile.windows(2).find_map(|w| {
            let (z0, z1) = (w[0][1], w[1][1]);
            if (z0 - z1).abs() > 0.0 && (z - z0) * (z - z1) <= 0.0 {
                let s = (z - z0) / (z1 - z0);
                Some(w[0][0] + s * (w[1][0] - w[0][0]))
            } else {
                None
            }
        })
    }

    pub fn mesh(&self) -> Result<Mesh, ProfileError> {
        Mesh::lathe(&self.profile, self.segments)
    }

    /// A vase-like bottle: base radius 0.04 m, belly 0.05 m at z = 0.06, neck 0.015 m at
    /// z = 0.16, with dark bands on the circles z = 0.03 and z = 0.11 and a mark on the
    /// first circle's plane.
    pub fn example_bottle() -> Lathe {
        let profile = vec![
            [0.0, 0.0],
            [0.04, 0.0],
            [0.047, 0.02],
            [0.05, 0.05],
            [0.048, 0.08],
            [0.04, 0.11],
            [0.025, 0.14],
            [0.015, 0.16],
            [0.015, 0.19],
            [0.0, 0.19],
        ];
        let mut l = Lathe {
            profile,
            segments: 256,
            colour: [0.85, 0.75, 0.55],
            band_colour: [0.05, 0.05, 0.08],
            bands: vec![Band::strip(0.03, 0.002), Band::strip(0.11, 0.002)],
            mark: None,
            mark_colour: [0.95, 0.1, 0.1],
        };
        let r = l.radius_at(0.03).expect("in the profile");
        l.mark = Some(Mark::disc(Point3::new(r, 0.0, 0.03), 0.006));
        l
    }
}

/// A mesh placed in T with a plain colour: robot links, camera frusta (the world view's
/// hook for everything that is not the target).
#[derive(Debug, Clone, PartialEq)]
pub struct PosedMesh {
    pub mesh: Mesh,
    pub target_from_mesh: Isometry3<f64>,
    pub colour: Rgb,
    /// false: drawn without shading (lines).
    pub lit: bool,
}

/// Everything the renderer draws.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    pub background: Rgb,
    pub light: Light,
    /// The dot boards: one for a planar target, the faces of a non-planar one's solid.
    pub boards: Vec<Board>,
    pub lathe: Option<Lathe>,
    /// Planes carrying images (natural targets).
    pub textures: Vec<TexturedPlane>,
    pub meshes: Vec<PosedMesh>,
}

impl Scene {
    /// A plain scene: mid-grey background, the default light, nothing else.
    pub fn empty() -> Scene {
        Scene {
            background: [0.25, 0.25, 0.25],
            light: Light::default(),
            boards: Vec::new(),
            lathe: None,
            textures: Vec::new(),
            meshes: Vec::new(),
        }
    }

    /// The board carrying `points` as dots of `radius` (m).
    pub fn planar(points: &[Point3<f64>], radius: f64) -> Scene {
        Scene {
            boards: vec![Board::around(points, radius, 3.0 * radius)],
            ..Scene::empty()
        }
    }

    /// A solid of revolution target.
    pub fn coaxial(lathe: Lathe) -> Scene {
        Scene {
            lathe: Some(lathe),
            ..Scene::empty()
        }
    }

    /// Every reason this scene cannot be drawn.
    pub fn check(&self) -> Result<(), String> {
        for b in &self.boards {
            if b.dots.len() > MAX_DOTS {
                return Err(format!(
                    "a board carries at most {MAX_DOTS} dots, got {}",
                    b.dots.len()
                ));
            }
            if b.dots
                .iter()
                .any(|d| !(d.radius.is_finite() && d.radius > 0.0))
            {
                return Err("dot radii must be positive".into());
            }
            if let Some(m) = b.marker {
                if m >= b.dots.len() {
                    return Err(format!(
                        "the marker is dot {m}, but the board carries {} dots",
                        b.dots.len()
                    ));
                }
            }
        }
        for t in &self.textures {
            let (w, h) = t.image.dimensions();
            if w == 0 || h == 0 {
                return Err("a textured plane's image is empty".into());
            }
            let size = t.max - t.min;
            if !(size.x.is_finite() && size.y.is_finite() && size.x > 0.0 && size.y > 0.0) {
                return Err(format!(
                    "a textured plane must have a positive size, got {} × {} m",
                    size.x, size.y
                ));
            }
            if !(t.gain.is_finite() && t.gain >= 0.0) {
                return Err(format!(
                    "a texture's gain must be finite and ≥ 0, got {}",
                    t.gain
                ));
            }
            if !(t.specular.is_finite()
                && t.specular >= 0.0
                && t.shininess.is_finite()
                && t.shininess >= 1.0)
            {
                return Err(format!(
                    "specular strength must be finite and ≥ 0 and the exponent ≥ 1, got {} and {}",
                    t.specular, t.shininess
                ));
            }
        }
        if let Some(l) = &self.lathe {
            if l.bands.len() > MAX_BANDS {
                return Err(format!("at most {MAX_BANDS} bands, got {}", l.bands.len()));
            }
        }
        Ok(())
    }
}
