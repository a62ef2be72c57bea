//! Mesh files (STL, OBJ, COLLADA `.dae`) read into one triangle list in metres with z up,
//! for the recording and for contact shapes alike.
//!
//! Reading is `mesh-loader`'s (openrr); what it leaves to the caller is done here: the
//! COLLADA `<up_axis>` (mesh-loader applies `<unit meter>` but not the up axis), the
//! per-mesh diffuse colours turned into vertex colours, and normals where a file has none.
//! The URDF `<mesh scale>` is not applied: a file is read once however many links use it,
//! each with its own scale.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A triangle mesh: vertices in metres in the mesh file's frame, z up.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TriMesh {
    /// Vertex positions, m.
    pub positions: Vec<[f32; 3]>,
    /// Unit vertex normals, one per position.
    pub normals: Vec<[f32; 3]>,
    /// Triangles, as indices into `positions`, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
    /// Vertex colours (RGBA, 0…1), one per position, if the file states any.
    pub colors: Option<Vec<[f32; 4]>>,
}

/// Which axis of a COLLADA file points up (`<asset><up_axis>`; the COLLADA 1.4 default is
/// `Y_UP`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum UpAxis {
    X,
    Y,
    Z,
}

/// The `<up_axis>` of a COLLADA document, from its `<asset>` (which comes first).
fn collada_up_axis(text: &str) -> UpAxis {
    let asset = text.find("</asset>").map_or(text, |end| &text[..end]);
    let value = asset
        .find("<up_axis>")
        .and_then(|i| {
            let rest = &asset[i + "<up_axis>".len()..];
            rest.find("</up_axis>").map(|j| rest[..j].trim())
        })
        .unwrap_or("Y_UP");
    match value {
        "X_UP" => UpAxis::X,
        "Z_UP" => UpAxis::Z,
        _ => UpAxis::Y,
    }
}

/// The rotation taking a file's up axis onto +z (COLLADA 1.4 §5 `up_axis`: Y_UP is a
/// +90° turn about x, X_UP a −90° turn about y), applied to a vector.
fn to_z_up(up: UpAxis, [x, y, z]: [f32; 3]) -> [f32; 3] {
    match up {
        UpAxis::Z => [x, y, z],
        UpAxis::Y => [x, -z, y],
        UpAxis::X => [-z, y, x],
    }
}

/// Mesh files read so far, by path: each file is read once however many visuals or
/// contact shapes use it (a failure too, with its reason).
#[derive(Debug, Default)]
pub struct MeshCache(HashMap<PathBuf, Result<Arc<TriMesh>, String>>);

impl MeshCache {
    /// The triangles of `file` ([`load_mesh`], the first time it is asked for).
    pub fn read(&mut self, file: &Path) -> Result<Arc<TriMesh>, String> {
        self.0
            .entry(file.to_path_buf())
            .or_insert_with(|| load_mesh(file).map(Arc::new))
            .clone()
    }
}

/// Reads a mesh file (STL ASCII or binary, OBJ, COLLADA) into one [`TriMesh`]; the file's
/// meshes are merged. A one-line reason if it cannot be read or holds no triangle.
pub fn load_mesh(path: &Path) -> Result<TriMesh, String> {
    let bytes =
        crate::util::files::read_bounded(path, crate::util::files::MAX_MESH_BYTES, "a mesh")
            .map_err(|e| e.to_string())?;
    let is_dae = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("dae"));
    let up = if is_dae {
        collada_up_axis(&String::from_utf8_lossy(&bytes[..bytes.len().min(1 << 16)]))
    } else {
        UpAxis::Z
    };
    let scene = mesh_loader::Loader::default()
        .load_from_slice(&bytes, path)
        .map_err(|e| e.to_string().replace('\n', " "))?;
    let mut out = TriMesh::default();
    let any_colour = scene.materials.iter().any(|m| m.color.diffuse.is_some())
        || scene.meshes.iter().any(|m| !m.colors[0].is_empty());
    let mut colors = Vec::new();
    for (k, m) in scene.meshes.iter().enumerate() {
        let base = out.positions.len() as u32;
        out.positions
            .extend(m.vertices.iter().map(|&v| to_z_up(up, v)));
        if m.normals.len() == m.vertices.len() {
            out.normals
                .extend(m.normals.iter().map(|&n| to_z_up(up, n)));
        } else {
            out.normals.extend(
                vertex_normals(&m.vertices, &m.faces)
                    .into_iter()
                    .map(|n| to_z_up(up, n)),
            );
        }
        out.triangles
            .extend(m.faces.iter().map(|f| f.map(|i| base + i)));
        if any_colour {
            let diffuse = scene
                .materials
                .get(k)
                .and_then(|mat| mat.color.diffuse)
                .unwrap_or([0.7, 0.7, 0.7, 1.0]);
            if m.colors[0].len() == m.vertices.len() {
                colors.extend_from_slice(&m.colors[0]);
            } else {
                colors.extend(std::iter::repeat_n(diffuse, m.vertices.len()));
            }
        }
    }
    if let Some(&bad) = out
        .triangles
        .iter()
        .flatten()
        .find(|&&i| i as usize >= out.positions.len())
    {
        return Err(format!(
            "has a triangle with vertex {bad} of {}",
            out.positions.len()
        ));
    }
    if out.triangles.is_empty() {
        return Err("holds no triangle".to_string());
    }
    out.colors = any_colour.then_some(colors);
    Ok(out)
}

/// Area-weighted vertex normals, for files that give none (OBJ without `vn`).
fn vertex_normals(vertices: &[[f32; 3]], faces: &[[u32; 3]]) -> Vec<[f32; 3]> {
    let mut n = vec![[0.0f32; 3]; vertices.len()];
    for f in faces {
        let Some([a, b, c]) = f
            .iter()
            .map(|&i| vertices.get(i as usize).copied())
            .collect::<Option<Vec<_>>>()
            .and_then(|v| <[[f32; 3]; 3]>::try_from(v).ok())
        else {
            continue;
        };
        let (u, v) = (
            [b[0] - a[0], b[1] - a[1], b[2] - a[2]],
            [c[0] - a[0], c[1] - a[1], c[2] - a[2]],
        );
        let cross = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        for &i in f {
            for k in 0..3 {
                n[i as usize][k] += cross[k];
            }
        }
    }
    for v in &mut n {
        let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if len > 0.0 {
            *v = v.map(|x| x / len);
        }
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn up_axes_turn_onto_z() {
        assert_eq!(
            collada_up_axis("<asset><up_axis>Z_UP</up_axis></asset>"),
            UpAxis::Z
        );
        assert_eq!(
            collada_up_axis("<asset> <up_axis> X_UP </up_axis></asset>"),
            UpAxis::X
        );
        // Absent: COLLADA's default; and only the asset's counts.
        assert_eq!(
            collada_up_axis("<asset></asset><extra><up_axis>Z_UP</up_axis></extra>"),
            UpAxis::Y
        );
        assert_eq!(to_z_up(UpAxis::Y, [0.0, 1.0, 0.0]), [0.0, 0.0, 1.0]);
        assert_eq!(to_z_up(UpAxis::X, [1.0, 0.0, 0.0]), [0.0, 0.0, 1.0]);
        // Proper rotations: x × y stays z.
        for up in [UpAxis::X, UpAxis::Y] {
            let (x, y, z) = (
                to_z_up(up, [1.0, 0.0, 0.0]),
                to_z_up(up, [0.0, 1.0, 0.0]),
                to_z_up(up, [0.0, 0.0, 1.0]),
            );
            let cross = [
                x[1] * y[2] - x[2] * y[1],
                x[2] * y[0] - x[0] * y[2],
                x[0] * y[1] - x[1] * y[0],
            ];
            assert_eq!(cross, z, "{up:?}");
        }
    }

    #[test]
    fn computed_normals_point_out_of_a_counter_clockwise_triangle() {
        let n = vertex_normals(
            &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            &[[0, 1, 2]],
        );
        assert_eq!(n, vec![[0.0, 0.0, 1.0]; 3]);
    }
}
