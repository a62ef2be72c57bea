//! What a link looks like: URDF `<visual>` geometry, mesh paths resolved the way ROS tools
//! resolve them, and the equivalent-inertia box drawn where a mesh cannot be used.
//!
//! The model keeps each visual as written (a mesh as its URI); [`ArmModel::resolve_visuals`]
//! turns the URIs into files once, at the edge, against a [`PackagePath`], so that loading a
//! robot for simulation never depends on where its meshes are.

use super::mesh::{MeshCache, TriMesh};
use super::{ArmModel, Inertial};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// One `<visual>` of a link.
#[derive(Debug, Clone, PartialEq)]
pub struct Visual {
    /// The URDF `name` attribute, if any.
    pub name: Option<String>,
    /// Pose of the geometry's frame in the link frame.
    pub origin: Isometry3<f64>,
    /// The shape.
    pub geometry: Geometry,
    /// Material colour (red, green, blue, alpha in 0…1): the visual's own `<color>`, else
    /// that of the robot-level `<material>` of the same name; `None` if neither states one.
    pub rgba: Option<[f64; 4]>,
}

/// URDF geometry. Primitives are centred on their frame; cylinders and capsules lie along
/// their frame's z axis (URDF convention).
#[derive(Debug, Clone, PartialEq)]
pub enum Geometry {
    /// A box with these full side lengths along x, y, z, m.
    Box {
        /// Side lengths, m.
        size_m: Vector3<f64>,
    },
    /// A cylinder along z.
    Cylinder {
        /// Radius, m.
        radius_m: f64,
        /// Length, m.
        length_m: f64,
    },
    /// A capsule along z: a cylinder of `length_m` with hemispherical caps (URDF 1.x
    /// extension read by urdf-rs).
    Capsule {
        /// Radius, m.
        radius_m: f64,
        /// Length of the cylindrical part, m.
        length_m: f64,
    },
    /// A sphere.
    Sphere {
        /// Radius, m.
        radius_m: f64,
    },
    /// A mesh file, by the URI the URDF gives (`package://`, `file://` or a path relative to
    /// the URDF), scaled per axis.
    Mesh {
        /// The `filename` attribute as written.
        uri: String,
        /// Scale per axis (default 1 1 1).
        scale: Vector3<f64>,
    },
}

/// Mesh formats svasim draws: STL, OBJ and COLLADA are read into triangles
/// ([`crate::model::mesh`]); glTF and GLB go to the viewer as they are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshFormat {
    /// STL, ASCII or binary.
    Stl,
    /// Wavefront OBJ.
    Obj,
    /// COLLADA (`.dae`), the format of most ROS description packages.
    Dae,
    /// glTF (JSON).
    Gltf,
    /// Binary glTF.
    Glb,
}

impl MeshFormat {
    /// The format of a file, from its extension (case-insensitive).
    pub fn from_path(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "stl" => Some(Self::Stl),
            "obj" => Some(Self::Obj),
            "dae" => Some(Self::Dae),
            "gltf" => Some(Self::Gltf),
            "glb" => Some(Self::Glb),
            _ => None,
        }
    }

    /// Whether svasim reads the file into triangles (else the viewer gets its bytes).
    pub fn is_read(self) -> bool {
        matches!(self, Self::Stl | Self::Obj | Self::Dae)
    }

    /// The IANA media type of the format.
    pub fn media_type(self) -> &'static str {
        match self {
            Self::Stl => "model/stl",
            Self::Obj => "model/obj",
            Self::Dae => "model/vnd.collada+xml",
            Self::Gltf => "model/gltf+json",
            Self::Glb => "model/gltf-binary",
        }
    }
}

/// The folders searched for `package://NAME/…` URIs, in order: those given on the command
/// line (`--package-path`), then the entries of `ROS_PACKAGE_PATH`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PackagePath {
    /// The folders, in search order.
    pub dirs: Vec<PathBuf>,
}

impl PackagePath {
    /// `explicit` folders first, then the `:`-separated (`;` on Windows) entries of
    /// `ros_package_path`; empty entries are dropped.
    pub fn new(explicit: &[PathBuf], ros_package_path: Option<&OsStr>) -> Self {
        let mut dirs = explicit.to_vec();
        if let Some(v) = ros_package_path {
            dirs.extend(std::env::split_paths(v).filter(|p| !p.as_os_str().is_empty()));
        }
        PackagePath { dirs }
    }

    /// `explicit` folders, then those of the `ROS_PACKAGE_PATH` environment variable.
    pub fn from_env(explicit: &[PathBuf]) -> Self {
        Self::new(explicit, std::env::var_os("ROS_PACKAGE_PATH").as_deref())
    }
}

/// How deep below a search-path folder `package.xml` files are looked for (rospack crawls
/// the whole tree; a bound keeps a search path such as `/` from taking minutes).
const CRAWL_DEPTH: usize = 4;

/// Why a mesh cannot be drawn: a one-line reason naming what was tried.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshProblem {
    /// The URI as written in the URDF.
    pub uri: String,
    /// What went wrong, with the paths tried.
    pub reason: String,
}

/// Resolves a mesh URI of the URDF at `urdf` to an existing file.
///
/// `package://NAME/REST` is looked up as ROS tools do: for each folder D of `packages`, D
/// itself if it is named NAME, then `D/NAME`, then any folder below D (to depth 4) holding a
/// `package.xml` whose `<name>` is NAME; last, the folders above the URDF (a URDF usually
/// lives inside its own package). `file:///abs` is an absolute path, and any other URI a path
/// relative to the URDF's folder (absolute paths stay as they are).
pub fn resolve_mesh_uri(
    uri: &str,
    urdf: &Path,
    packages: &PackagePath,
) -> Result<PathBuf, MeshProblem> {
    let problem = |reason: String| MeshProblem {
        uri: uri.to_string(),
        reason,
    };
    let urdf_dir = match urdf.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let (candidates, no_package) = if let Some(rest) = uri.strip_prefix("package://") {
        let (name, rel) = rest.split_once('/').unwrap_or((rest, ""));
        if name.is_empty() || rel.is_empty() {
            return Err(problem(
                "is not of the form package://NAME/PATH".to_string(),
            ));
        }
        let roots = package_roots(name, &urdf_dir, packages);
        let searched: Vec<String> = packages
            .dirs
            .iter()
            .map(|d| d.display().to_string())
            .collect();
        let none = roots.is_empty().then(|| {
            format!(
                "not found: no package '{name}' on the search path [{}] nor above the URDF \
                 (give --package-path DIR or set ROS_PACKAGE_PATH)",
                searched.join(", ")
            )
        });
        (roots.into_iter().map(|r| r.join(rel)).collect(), none)
    } else if let Some(rest) = uri.strip_prefix("file://") {
        let p = PathBuf::from(rest);
        (
            vec![if p.is_absolute() { p } else { urdf_dir.join(p) }],
            None,
        )
    } else if uri.contains("://") {
        return Err(problem(
            "has an unsupported scheme (svasim reads package://, file:// and plain paths)"
                .to_string(),
        ));
    } else {
        (vec![urdf_dir.join(uri)], None)
    };
    if let Some(reason) = no_package {
        return Err(problem(reason));
    }
    if let Some(found) = candidates.iter().find(|p| p.is_file()) {
        // Checked here, where `check` sees it too, not only when the recording copies it.
        return crate::util::files::check_regular(
            found,
            crate::util::files::MAX_MESH_BYTES,
            "a mesh",
        )
        .map(|_| found.clone())
        .map_err(|e| problem(format!("{}: {e}", found.display())));
    }
    let tried: Vec<String> = candidates.iter().map(|p| p.display().to_string()).collect();
    Err(problem(format!("not found (tried {})", tried.join(", "))))
}

/// Folders that can be package NAME, in search order, without duplicates.
fn package_roots(name: &str, urdf_dir: &Path, packages: &PackagePath) -> Vec<PathBuf> {
    let mut roots: Vec<PathBuf> = Vec::new();
    let mut push = |p: PathBuf| {
        if !roots.contains(&p) {
            roots.push(p);
        }
    };
    for d in &packages.dirs {
        if d.file_name() == Some(OsStr::new(name)) && d.is_dir() {
            push(d.clone());
        }
        if d.join(name).is_dir() {
            push(d.join(name));
        }
        for p in crawl_for_package(d, name, CRAWL_DEPTH) {
            push(p);
        }
    }
    let start = urdf_dir
        .canonicalize()
        .unwrap_or_else(|_| urdf_dir.to_path_buf());
    for a in start.ancestors() {
        if a.file_name() == Some(OsStr::new(name)) || package_xml_name(a).as_deref() == Some(name) {
            push(a.to_path_buf());
        }
    }
    roots
}

/// Folders below `dir` (itself included) whose `package.xml` names package `name`.
/// Like rospack, it does not descend into a package, nor into hidden folders.
fn crawl_for_package(dir: &Path, name: &str, depth: usize) -> Vec<PathBuf> {
    if let Some(n) = package_xml_name(dir) {
        return if n == name {
            vec![dir.to_path_buf()]
        } else {
            Vec::new()
        };
    }
    if depth == 0 {
        return Vec::new();
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut subdirs: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
        .filter(|e| !e.file_name().to_string_lossy().starts_with('.'))
        .map(|e| e.path())
        .collect();
    // Directory order is the file system's; sorting keeps the result reproducible.
    subdirs.sort();
    subdirs
        .iter()
        .flat_map(|s| crawl_for_package(s, name, depth - 1))
        .collect()
}

/// The `<name>` of `dir/package.xml`, if that file exists and states one.
fn package_xml_name(dir: &Path) -> Option<String> {
    let raw = std::fs::read_to_string(dir.join("package.xml")).ok()?;
    // Comments may mention `<name>` too; only the element counts.
    let mut text = String::with_capacity(raw.len());
    let mut rest = raw.as_str();
    while let Some(i) = rest.find("<!--") {
        text.push_str(&rest[..i]);
        rest = rest[i..].find("-->").map_or("", |j| &rest[i + j + 3..]);
    }
    text.push_str(rest);
    let start = text.find("<name>")? + "<name>".len();
    let end = text[start..].find("</name>")? + start;
    Some(text[start..end].trim().to_string())
}

impl Inertial {
    /// The uniform box with this mass and inertia: its pose in the link frame (centred on
    /// the centre of mass, edges along the principal axes) and its side lengths, m.
    ///
    /// A box of sides a, b, c has I₁ = m(b² + c²)/12 about the axis along a, so
    /// a² = 6(I₂ + I₃ − I₁)/m; the triangle inequality the loader checks keeps it ≥ 0.
    pub fn equivalent_box(&self) -> (Isometry3<f64>, Vector3<f64>) {
        let eig = self.inertia_kgm2.symmetric_eigen();
        let i = eig.eigenvalues;
        let side = |k: usize| {
            let (a, b, c) = (i[k], i[(k + 1) % 3], i[(k + 2) % 3]);
            (6.0 * (b + c - a) / self.mass_kg).max(0.0).sqrt()
        };
        let mut axes: Matrix3<f64> = eig.eigenvectors;
        if axes.determinant() < 0.0 {
            // Eigenvectors come with arbitrary signs; a rotation needs a right-handed frame.
            axes.set_column(2, &(-axes.column(2)));
        }
        let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(axes));
        (
            Isometry3::from_parts(Translation3::from(self.com_m), rot),
            Vector3::new(side(0), side(1), side(2)),
        )
    }
}

/// A visual ready to draw: primitives as they are, meshes as existing files.
#[derive(Debug, Clone, PartialEq)]
pub struct DrawnVisual {
    /// Pose of the shape's frame in the link frame.
    pub origin: Isometry3<f64>,
    /// What to draw.
    pub shape: DrawnShape,
    /// Colour, if the URDF states one.
    pub rgba: Option<[f64; 4]>,
    /// Whether this is the equivalent-inertia box standing in for a mesh.
    pub stand_in: bool,
}

/// A shape to draw.
#[derive(Debug, Clone, PartialEq)]
pub enum DrawnShape {
    /// A primitive (never [`Geometry::Mesh`]).
    Primitive(Geometry),
    /// A mesh file that exists and could be read.
    Mesh {
        /// The file.
        path: PathBuf,
        /// Its format.
        format: MeshFormat,
        /// Scale per axis.
        scale: Vector3<f64>,
        /// Its triangles (STL, OBJ, DAE), shared by every visual using the same file;
        /// `None` for glTF and GLB, which the viewer reads itself.
        triangles: Option<Arc<TriMesh>>,
    },
}

/// A mesh that could not be used, and what is drawn instead.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshWarning {
    /// The URDF file.
    pub urdf: PathBuf,
    /// Link name.
    pub link: String,
    /// What the mesh is drawn for: `visual`, or `collision` for a link without visuals.
    pub element: &'static str,
    /// Index of that element in the link.
    pub visual: usize,
    /// The problem.
    pub problem: MeshProblem,
    /// Whether the equivalent-inertia box stands in (false: the link has no inertial).
    pub stand_in: bool,
}

impl std::fmt::Display for MeshWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: link '{}' {} {}: mesh '{}' {}; {}",
            self.urdf.display(),
            self.link,
            self.element,
            self.visual,
            self.problem.uri,
            self.problem.reason,
            if self.stand_in {
                "drawing the link as its equivalent-inertia box"
            } else {
                "the link has no inertial, so nothing is drawn for it"
            }
        )
    }
}

/// The format of the resolved mesh file `path` and, for the formats svasim reads, its
/// triangles; a problem naming the file if it is in no known format or cannot be read.
fn read_mesh(
    uri: &str,
    path: PathBuf,
    cache: &mut MeshCache,
) -> Result<(PathBuf, MeshFormat, Option<Arc<TriMesh>>), MeshProblem> {
    let problem = |reason: String| MeshProblem {
        uri: uri.to_string(),
        reason,
    };
    let Some(format) = MeshFormat::from_path(&path) else {
        return Err(problem(format!(
            "at {} is in a format svasim cannot show (it reads STL, OBJ, COLLADA .dae, glTF \
             and GLB)",
            path.display()
        )));
    };
    if !format.is_read() {
        return Ok((path, format, None));
    }
    let read = cache.read(&path);
    match read {
        Ok(m) => Ok((path, format, Some(m))),
        Err(reason) => Err(problem(format!(
            "at {} cannot be read: {reason}",
            path.display()
        ))),
    }
}

impl ArmModel {
    /// The visuals of every link (by `LinkId` index) with meshes resolved against `packages`,
    /// and a warning for each mesh that cannot be used. A link without `<visual>` is drawn
    /// by its `<collision>` shapes. A link with a mesh that cannot be used is drawn, in its
    /// place, as the equivalent-inertia box of its `<inertial>` (once per link).
    pub fn resolve_visuals(
        &self,
        packages: &PackagePath,
    ) -> (Vec<Vec<DrawnVisual>>, Vec<MeshWarning>) {
        let mut warnings = Vec::new();
        let mut cache = MeshCache::default();
        let drawn = self
            .links
            .iter()
            .map(|link| {
                let mut out = Vec::new();
                let mut boxed = false;
                // A link with no visual is drawn by its collision shapes (as RViz shows
                // them when asked): a URDF written for simulation alone, such as the
                // shipped exoskeletons', would otherwise draw nothing of the robot.
                let (element, shapes) = if link.visuals.is_empty() {
                    ("collision", &link.collisions)
                } else {
                    ("visual", &link.visuals)
                };
                for (k, v) in shapes.iter().enumerate() {
                    let shape = match &v.geometry {
                        Geometry::Mesh { uri, scale } => {
                            match resolve_mesh_uri(uri, &self.source, packages)
                                .and_then(|p| read_mesh(uri, p, &mut cache))
                            {
                                Ok((path, format, triangles)) => DrawnShape::Mesh {
                                    path,
                                    format,
                                    scale: *scale,
                                    triangles,
                                },
                                Err(problem) => {
                                    warnings.push(MeshWarning {
                                        urdf: self.source.clone(),
                                        link: link.name.clone(),
                                        element,
                                        visual: k,
                                        problem,
                                        stand_in: link.inertial.is_some(),
                                    });
                                    if let (Some(inertial), false) = (&link.inertial, boxed) {
                                        boxed = true;
                                        let (origin, size_m) = inertial.equivalent_box();
                                        out.push(DrawnVisual {
                                            origin,
                                            shape: DrawnShape::Primitive(Geometry::Box { size_m }),
                                            rgba: v.rgba,
                                            stand_in: true,
                                        });
                                    }
                                    continue;
                                }
                            }
                        }
                        g => DrawnShape::Primitive(g.clone()),
                    };
                    out.push(DrawnVisual {
                        origin: v.origin,
                        shape,
                        rgba: v.rgba,
                        stand_in: false,
                    });
                }
                out
            })
            .collect();
        (drawn, warnings)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("svasim-visual-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn equivalent_box_recovers_a_rotated_box() {
        let (m, a, b, c) = (2.0, 0.1, 0.2, 0.3);
        let diag = Vector3::new(b * b + c * c, a * a + c * c, a * a + b * b) * (m / 12.0);
        let r = Rotation3::from_euler_angles(0.3, -0.4, 1.2);
        let inertial = Inertial {
            mass_kg: m,
            com_m: Vector3::new(0.01, 0.02, 0.03),
            inertia_kgm2: r.matrix() * Matrix3::from_diagonal(&diag) * r.matrix().transpose(),
        };
        let (pose, sides) = inertial.equivalent_box();
        assert_eq!(pose.translation.vector, inertial.com_m);
        // The box's own inertia, rotated by the returned pose, is the tensor we started from.
        let s2 = sides.component_mul(&sides);
        let own = Vector3::new(s2.y + s2.z, s2.x + s2.z, s2.x + s2.y) * (m / 12.0);
        let rm = pose.rotation.to_rotation_matrix();
        let back = rm.matrix() * Matrix3::from_diagonal(&own) * rm.matrix().transpose();
        assert!((back - inertial.inertia_kgm2).norm() < 1e-15, "{back}");
        let mut got = [sides.x, sides.y, sides.z];
        got.sort_by(f64::total_cmp);
        for (g, e) in got.iter().zip([a, b, c]) {
            assert!((g - e).abs() < 1e-12, "{got:?}");
        }
    }

    #[test]
    fn package_uris_resolve_through_the_search_path_and_above_the_urdf() {
        let d = scratch("pkg");
        // A package found by folder name, one found by package.xml deeper down, and a URDF
        // inside a third package that refers to itself.
        std::fs::create_dir_all(d.join("a/plain_pkg/meshes")).unwrap();
        std::fs::write(d.join("a/plain_pkg/meshes/m.stl"), "solid x\nendsolid x\n").unwrap();
        std::fs::create_dir_all(d.join("b/src/renamed/meshes")).unwrap();
        std::fs::write(
            d.join("b/src/renamed/package.xml"),
            "<!-- not this <name>x</name> --><package><name> xml_pkg </name></package>",
        )
        .unwrap();
        std::fs::write(d.join("b/src/renamed/meshes/m.obj"), "v 0 0 0\n").unwrap();
        std::fs::create_dir_all(d.join("self_pkg/urdf")).unwrap();
        std::fs::write(d.join("self_pkg/m.stl"), "solid x\nendsolid x\n").unwrap();
        let urdf = d.join("self_pkg/urdf/r.urdf");
        let sp = PackagePath::new(&[d.join("a")], Some(d.join("b").as_os_str()));
        assert_eq!(
            resolve_mesh_uri("package://plain_pkg/meshes/m.stl", &urdf, &sp).unwrap(),
            d.join("a/plain_pkg/meshes/m.stl")
        );
        assert_eq!(
            resolve_mesh_uri("package://xml_pkg/meshes/m.obj", &urdf, &sp).unwrap(),
            d.join("b/src/renamed/meshes/m.obj")
        );
        let own = resolve_mesh_uri("package://self_pkg/m.stl", &urdf, &PackagePath::default());
        assert_eq!(
            own.unwrap().canonicalize().unwrap(),
            d.join("self_pkg/m.stl").canonicalize().unwrap()
        );
        // file:// and relative paths.
        let abs = format!("file://{}", d.join("self_pkg/m.stl").display());
        assert!(resolve_mesh_uri(&abs, &urdf, &sp).is_ok());
        assert_eq!(
            resolve_mesh_uri("../m.stl", &urdf, &sp).unwrap(),
            d.join("self_pkg/urdf/../m.stl")
        );
        // Failures name what was tried.
        let e = resolve_mesh_uri("package://plain_pkg/meshes/gone.stl", &urdf, &sp).unwrap_err();
        assert!(
            e.reason
                .contains(&d.join("a/plain_pkg/meshes/gone.stl").display().to_string()),
            "{e:?}"
        );
        let e = resolve_mesh_uri("package://nowhere/x.stl", &urdf, &sp).unwrap_err();
        assert!(e.reason.contains("no package 'nowhere'"), "{e:?}");
        assert!(
            e.reason.contains(&d.join("a").display().to_string()),
            "{e:?}"
        );
        let e = resolve_mesh_uri("http://example.org/x.stl", &urdf, &sp).unwrap_err();
        assert!(e.reason.contains("unsupported scheme"), "{e:?}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn package_path_puts_explicit_folders_first() {
        let joined = std::env::join_paths(["/x", "", "/y"]).unwrap();
        let sp = PackagePath::new(&[PathBuf::from("/cli")], Some(&joined));
        assert_eq!(
            sp.dirs,
            [
                PathBuf::from("/cli"),
                PathBuf::from("/x"),
                PathBuf::from("/y")
            ]
        );
    }

    #[test]
    fn mesh_formats_come_from_the_extension() {
        assert_eq!(
            MeshFormat::from_path(Path::new("a/B.STL")),
            Some(MeshFormat::Stl)
        );
        assert_eq!(
            MeshFormat::from_path(Path::new("b.obj")),
            Some(MeshFormat::Obj)
        );
        assert_eq!(
            MeshFormat::from_path(Path::new("c.DAE")),
            Some(MeshFormat::Dae)
        );
        assert_eq!(MeshFormat::from_path(Path::new("c.ply")), None);
        assert_eq!(MeshFormat::Glb.media_type(), "model/gltf-binary");
    }
}
