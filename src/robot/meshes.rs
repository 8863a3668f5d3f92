//! Mesh files of a URDF: where `<mesh filename>` points (`package://NAME/…`, `file://…`,
//! or a path relative to the URDF's folder), and a stand-in box for a mesh that cannot be
//! found or read (rapier itself would drop the shape without a word).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rapier3d_urdf::urdf_rs;

/// Where `package://NAME/…` URIs are looked up.
#[derive(Debug, Clone, Default)]
pub struct PackagePaths {
    /// `NAME` → the package's folder (or a folder holding it further down, found by its
    /// `package.xml`), searched first.
    pub packages: BTreeMap<String, PathBuf>,
    /// Folders each holding package folders named `NAME` (the `ROS_PACKAGE_PATH`
    /// convention), searched in order; a folder that is itself named `NAME` is that
    /// package; then the packages further down each, by the name their `package.xml`
    /// gives.
    pub search: Vec<PathBuf>,
}

impl PackagePaths {
    /// The folders of a `ROS_PACKAGE_PATH`-style value (colon-separated, empty entries
    /// skipped).
    pub fn split_search_path(value: &str) -> Vec<PathBuf> {
        value
            .split(':')
            .filter(|s| !s.is_empty())
            .map(PathBuf::from)
            .collect()
    }

    fn package(&self, name: &str) -> Result<PathBuf, String> {
        if let Some(dir) = self.packages.get(name) {
            // The package itself, or a folder holding it (a repository of packages).
            if dir.join(PACKAGE_XML).is_file() || !dir.is_dir() {
                return Ok(dir.clone());
            }
            return Ok(find_package(dir, name, PACKAGE_SEARCH_DEPTH).unwrap_or_else(|| dir.clone()));
        }
        for dir in &self.search {
            let inside = dir.join(name);
            if inside.is_dir() {
                return Ok(inside);
            }
            if dir.file_name().is_some_and(|n| n == name) && dir.is_dir() {
                return Ok(dir.clone());
            }
        }
        // Nested packages (a workspace's `src/REPO/NAME/package.xml`).
        for dir in &self.search {
            if let Some(found) = find_package(dir, name, PACKAGE_SEARCH_DEPTH) {
                return Ok(found);
            }
        }
        let searched = if self.search.is_empty() {
            "ROS_PACKAGE_PATH is not set".to_owned()
        } else {
            format!(
                "not in ROS_PACKAGE_PATH ({})",
                self.search
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(":")
            )
        };
        Err(format!(
            "package `{name}` not found: not in robot.package_paths, {searched}"
        ))
    }
}

/// A ROS package's manifest, naming it: `<package><name>NAME</name>…`.
const PACKAGE_XML: &str = "package.xml";

/// How many folder levels below a search folder a package is looked for.
const PACKAGE_SEARCH_DEPTH: usize = 4;

/// The name a `package.xml` gives its package, if it can be read.
fn manifest_name(path: &Path) -> Option<String> {
    let text = std::fs::read_to_string(path).ok()?;
    let doc = roxmltree::Document::parse(&text).ok()?;
    let root = doc.root_element();
    let name = root.children().find(|n| n.has_tag_name("name"))?;
    Some(name.text()?.trim().to_owned())
}

/// The folder under `dir` (itself included, at most `depth` levels down, hidden folders
/// skipped, in name order) whose `package.xml` names package `name`.
fn find_package(dir: &Path, name: &str, depth: usize) -> Option<PathBuf> {
    let manifest = dir.join(PACKAGE_XML);
    if manifest.is_file() {
        // A package does not hold other packages (the ROS convention).
        return (manifest_name(&manifest).as_deref() == Some(name)).then(|| dir.to_owned());
    }
    if depth == 0 {
        return None;
    }
    let mut subdirs: Vec<PathBuf> = std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok())
        .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
        .filter(|e| !e.file_name().to_string_lossy().starts_with('.'))
        .map(|e| e.path())
        .collect();
    subdirs.sort();
    subdirs
        .iter()
        .find_map(|d| find_package(d, name, depth - 1))
}

/// The file a `<mesh filename>` names.
pub(crate) fn resolve(
    uri: &str,
    urdf_dir: &Path,
    packages: &PackagePaths,
) -> Result<PathBuf, String> {
    if let Some(rest) = uri.strip_prefix("package://") {
        let (name, inner) = rest.split_once('/').unwrap_or((rest, ""));
        if name.is_empty() {
            return Err("`package://` names no package".into());
        }
        return Ok(packages.package(name)?.join(inner));
    }
    if let Some(rest) = uri.strip_prefix("file://") {
        // `file:///abs/path`, or (leniently) `file://relative/path`.
        return Ok(urdf_dir.join(rest));
    }
    if let Some((scheme, _)) = uri.split_once("://") {
        if !scheme.is_empty()
            && scheme
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '+')
        {
            return Err(format!(
                "`{scheme}://` URIs are not supported (package://, file:// or a path)"
            ));
        }
    }
    Ok(urdf_dir.join(uri))
}

/// `path` as a user finds it: absolute (from the working folder), with `.` and `..`
/// taken out lexically (`scenarios/../assets/a.stl` → `/…/assets/a.stl`).
pub(crate) fn shown(path: &Path) -> PathBuf {
    use std::path::Component;
    let absolute = if path.is_absolute() {
        path.to_owned()
    } else {
        std::env::current_dir()
            .map(|d| d.join(path))
            .unwrap_or_else(|_| path.to_owned())
    };
    let mut out = PathBuf::new();
    for c in absolute.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
            }
            other => out.push(other.as_os_str()),
        }
    }
    out
}

/// Why rapier's mesh loader cannot turn the file into a collision shape, if it cannot
/// (rapier3d-urdf would then drop the shape without a word).
fn read_problem(path: &Path) -> Option<String> {
    let converter = rapier3d::geometry::MeshConverter::TriMesh;
    let scale = rapier3d::math::Vector::splat(1.0);
    match rapier3d_meshloader::load_from_path(path, &converter, scale) {
        Err(e) => Some(format!("{} cannot be read: {e}", shown(path).display())),
        Ok(shapes) if shapes.is_empty() => Some(format!("{} holds no mesh", shown(path).display())),
        Ok(shapes) => shapes.into_iter().find_map(|s| {
            s.err().map(|e| {
                format!(
                    "{} is not a valid triangle mesh: {e}",
                    shown(path).display()
                )
            })
        }),
    }
}

/// Every mesh's file name becomes the path it resolves to; meshes that cannot be found or
/// read (unknown package, missing file, unknown format, unreadable or empty contents) are
/// replaced so that the link keeps a shape: a visual mesh by the link's first collision
/// geometry that loads (at its origin), anything else by a small box. Each replacement
/// is reported, with the file's absolute path.
pub(crate) fn resolve_meshes(
    urdf: &mut urdf_rs::Robot,
    urdf_dir: &Path,
    packages: &PackagePaths,
) -> Vec<String> {
    let mut warnings = Vec::new();
    // The problem with a mesh geometry (its file name resolved when there is none).
    let check = |link: &str, what: &str, g: &mut urdf_rs::Geometry| -> Option<String> {
        let urdf_rs::Geometry::Mesh { filename, .. } = g else {
            return None;
        };
        let problem = match resolve(filename, urdf_dir, packages) {
            Err(p) => Some(p),
            Ok(path) => {
                let ext = path
                    .extension()
                    .map(|e| e.to_string_lossy().to_lowercase())
                    .unwrap_or_default();
                let problem = if !matches!(ext.as_str(), "stl" | "obj" | "dae") {
                    Some(format!("format `.{ext}` is not supported (stl, obj, dae)"))
                } else if !path.is_file() {
                    Some(format!("{} does not exist", shown(&path).display()))
                } else {
                    read_problem(&path)
                };
                if problem.is_none() {
                    *filename = path.to_string_lossy().into_owned();
                }
                problem
            }
        };
        problem.map(|p| format!("<link name=\"{link}\"> <{what}> mesh `{filename}`: {p}"))
    };
    let the_box = || urdf_rs::Geometry::Box {
        size: urdf_rs::Vec3([0.05, 0.05, 0.05]),
    };
    for l in &mut urdf.links {
        let name = l.name.clone();
        // Collision geometry first: a missing visual mesh falls back to it.
        let mut usable = None;
        for c in &mut l.collision {
            match check(&name, "collision", &mut c.geometry) {
                Some(w) => {
                    warnings.push(format!("{w}; replaced by a 5 cm box"));
                    c.geometry = the_box();
                }
                None => usable = usable.or_else(|| Some((c.geometry.clone(), c.origin.clone()))),
            }
        }
        for v in &mut l.visual {
            if let Some(w) = check(&name, "visual", &mut v.geometry) {
                match &usable {
                    Some((geometry, origin)) => {
                        warnings.push(format!("{w}; replaced by the link's collision geometry"));
                        v.geometry = geometry.clone();
                        v.origin = origin.clone();
                    }
                    None => {
                        warnings.push(format!("{w}; replaced by a 5 cm box"));
                        v.geometry = the_box();
                    }
                }
            }
        }
    }
    warnings
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uris_resolve_by_kind() {
        let dir = Path::new("/robots/arm");
        let mut p = PackagePaths::default();
        p.packages
            .insert("arm_support".into(), "/opt/arm_support".into());
        assert_eq!(
            resolve("package://arm_support/meshes/a.stl", dir, &p).unwrap(),
            Path::new("/opt/arm_support/meshes/a.stl")
        );
        assert_eq!(
            resolve("file:///m/a.stl", dir, &p).unwrap(),
            Path::new("/m/a.stl")
        );
        assert_eq!(
            resolve("meshes/a.stl", dir, &p).unwrap(),
            Path::new("/robots/arm/meshes/a.stl")
        );
        let e = resolve("package://other/a.stl", dir, &p).unwrap_err();
        assert!(e.contains("package `other` not found"), "{e}");
        assert!(e.contains("ROS_PACKAGE_PATH is not set"), "{e}");
        let e = resolve("http://example.com/a.stl", dir, &p).unwrap_err();
        assert!(e.contains("`http://` URIs are not supported"), "{e}");
    }

    #[test]
    fn shown_paths_are_absolute_without_dots() {
        assert_eq!(
            shown(Path::new("/a/scenarios/../assets/./m.stl")),
            Path::new("/a/assets/m.stl")
        );
        let relative = shown(Path::new("x/../y.stl"));
        assert!(
            relative.is_absolute() && relative.ends_with("y.stl"),
            "{relative:?}"
        );
        assert!(!relative.to_string_lossy().contains(".."));
    }

    /// A package two folders down a search folder (or a `package_paths` folder) is found
    /// by the name its `package.xml` gives, not by its folder's name.
    #[test]
    fn nested_packages_are_found_by_their_manifest() {
        let root = std::env::temp_dir().join(format!("servocell-pkg-{}", std::process::id()));
        let pkg = root.join("src/vendor_repo/arm_pkg_folder");
        std::fs::create_dir_all(pkg.join("meshes")).unwrap();
        std::fs::create_dir_all(root.join("src/other/thing")).unwrap();
        std::fs::write(
            root.join("src/other/thing/package.xml"),
            "<package format=\"3\"><name>thing</name></package>",
        )
        .unwrap();
        std::fs::write(
            pkg.join("package.xml"),
            "<?xml version=\"1.0\"?>\n<package format=\"2\">\n  <name> arm_support </name>\n</package>",
        )
        .unwrap();
        let dir = Path::new("/robots/arm");
        let search = PackagePaths {
            search: vec![root.clone()],
            ..Default::default()
        };
        assert_eq!(
            resolve("package://arm_support/meshes/a.stl", dir, &search).unwrap(),
            pkg.join("meshes/a.stl")
        );
        let mut given = PackagePaths::default();
        given
            .packages
            .insert("arm_support".into(), root.join("src"));
        assert_eq!(
            resolve("package://arm_support/meshes/a.stl", dir, &given).unwrap(),
            pkg.join("meshes/a.stl")
        );
        let e = resolve("package://missing/a.stl", dir, &search).unwrap_err();
        assert!(e.contains("package `missing` not found"), "{e}");
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn the_search_path_splits_on_colons() {
        assert_eq!(
            PackagePaths::split_search_path("/a::/b:"),
            vec![PathBuf::from("/a"), PathBuf::from("/b")]
        );
    }
}
