//! The static part of a recording, logged once when it opens: the series' names, the
//! arrows' styles, the world's view coordinates, and every body's geometry (primitives and
//! meshes) with its pose.

use super::{f32x3, strict, transform, RecordingLayout, RrdStream};
use crate::format::record::scene::{Body, Scene, Shape, ShapeKind};
use crate::format::record::RecordError;
use rerun::{
    Arrows3D, Asset3D, Boxes3D, Capsules3D, Color, Cylinders3D, Ellipsoids3D, FillMode,
    RecordingStream, SeriesLines, ViewCoordinates,
};

impl RrdStream {
    /// Logs everything static of `layout`, in the order the reader and viewer meet it.
    pub(super) fn log_statics(&self, layout: &RecordingLayout) -> Result<(), RecordError> {
        let rec = self.rec().clone();
        self.log_series_names(&rec, layout)?;
        self.log_scene_styles(&rec, &layout.scene)?;
        for body in &layout.scene.bodies {
            self.log_body(&rec, body)?;
        }
        for group in &self.meshes {
            group.log_static(&rec).map_err(|e| self.rerun_error(e))?;
        }
        Ok(())
    }

    fn invalid(&self, reason: String) -> RecordError {
        RecordError::InvalidLog {
            path: self.name.clone(),
            reason,
        }
    }

    /// Each series' label, for the viewer's legend.
    fn log_series_names(
        &self,
        rec: &RecordingStream,
        layout: &RecordingLayout,
    ) -> Result<(), RecordError> {
        for (s, entity) in layout.series.iter().zip(&self.series) {
            let mut lines = SeriesLines::new().with_names([s.label.as_str()]);
            if let Some([r, g, b, a]) = s.rgba {
                lines = lines.with_colors([Color::from_unmultiplied_rgba(r, g, b, a)]);
            }
            rec.log_static(entity.clone(), &lines)
                .map_err(|e| self.rerun_error(e))?;
        }
        Ok(())
    }

    /// The arrows' colours and radii, and the world's axes (z up) at the scene's root.
    fn log_scene_styles(&self, rec: &RecordingStream, scene: &Scene) -> Result<(), RecordError> {
        let err = |e: rerun::RecordingStreamError| self.rerun_error(e);
        for (spec, entity) in scene.arrows.iter().zip(&self.arrows) {
            let [r, g, b, a] = spec.rgba;
            rec.log_static(
                entity.clone(),
                &Arrows3D::update_fields()
                    .with_colors([Color::from_unmultiplied_rgba(r, g, b, a)])
                    .with_radii([spec.radius_m as f32]),
            )
            .map_err(err)?;
        }
        if !scene.root.is_empty() {
            let root = strict(&scene.root).map_err(|reason| self.invalid(reason))?;
            rec.log_static(root, &ViewCoordinates::RIGHT_HAND_Z_UP())
                .map_err(err)?;
        }
        Ok(())
    }

    /// A body: its pose if it does not move (a moving body's poses are rows), and each of
    /// its shapes.
    fn log_body(&self, rec: &RecordingStream, body: &Body) -> Result<(), RecordError> {
        let body_path = strict(&body.entity_path).map_err(|reason| self.invalid(reason))?;
        if !body.moving {
            rec.log_static(body_path.clone(), &transform(&body.pose))
                .map_err(|e| self.rerun_error(e))?;
        }
        // Meshes read into triangles are logged once per file (`meshes`).
        for shape in body
            .shapes
            .iter()
            .filter(|s| !matches!(s.kind, ShapeKind::TriMesh { .. }))
        {
            self.log_shape(rec, body, shape)?;
        }
        Ok(())
    }

    /// One shape of `body`: its geometry and its pose in the body.
    fn log_shape(
        &self,
        rec: &RecordingStream,
        body: &Body,
        shape: &Shape,
    ) -> Result<(), RecordError> {
        let err = |e: rerun::RecordingStreamError| self.rerun_error(e);
        let path = strict(&format!("{}/{}", body.entity_path, shape.name))
            .map_err(|reason| self.invalid(reason))?;
        let [r, g, b, a] = shape.rgba;
        let colour = Color::from_unmultiplied_rgba(r, g, b, a);
        let mut t = transform(&shape.pose);
        match &shape.kind {
            ShapeKind::Box { half_size_m } => rec.log_static(
                path.clone(),
                &Boxes3D::from_half_sizes([f32x3(*half_size_m)])
                    .with_colors([colour])
                    .with_fill_mode(FillMode::Solid),
            ),
            ShapeKind::Cylinder { radius_m, length_m } => rec.log_static(
                path.clone(),
                &Cylinders3D::from_lengths_and_radii([*length_m as f32], [*radius_m as f32])
                    .with_colors([colour])
                    .with_fill_mode(FillMode::Solid),
            ),
            ShapeKind::Capsule { radius_m, length_m } => rec.log_static(
                path.clone(),
                // rerun's capsule runs from its origin along +z; URDF's is centred.
                &Capsules3D::from_lengths_and_radii([*length_m as f32], [*radius_m as f32])
                    .with_translations([[0.0, 0.0, -(*length_m as f32) / 2.0]])
                    .with_colors([colour])
                    .with_fill_mode(FillMode::Solid),
            ),
            ShapeKind::Sphere { radius_m } => rec.log_static(
                path.clone(),
                &Ellipsoids3D::from_radii([*radius_m as f32])
                    .with_colors([colour])
                    .with_fill_mode(FillMode::Solid),
            ),
            // Logged once per file, with the other shapes drawing it (`meshes`).
            ShapeKind::TriMesh { .. } => return Ok(()),
            ShapeKind::Mesh {
                path: file,
                media_type,
                scale,
            } => {
                let bytes = crate::util::files::read_bounded(
                    file,
                    crate::util::files::MAX_MESH_BYTES,
                    "a mesh",
                )
                .map_err(|e| RecordError::Asset {
                    path: self.name.clone(),
                    asset: file.clone(),
                    source: std::io::Error::other(e.to_string()),
                })?;
                t = t.with_scale(f32x3(*scale));
                rec.log_static(
                    path.clone(),
                    &Asset3D::from_file_contents(bytes, Some(*media_type))
                        .with_albedo_factor(colour.0),
                )
            }
        }
        .map_err(err)?;
        rec.log_static(path, &t).map_err(err)?;
        Ok(())
    }
}
