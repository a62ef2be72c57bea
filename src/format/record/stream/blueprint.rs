//! The recording's blueprint: the viewer layout of a [`Layout`] as rerun containers and
//! views.

use crate::format::record::format::SIM_TIME;
use crate::format::record::scene::{framing_eye, Eye, Layout, Pose, ViewKind};
use crate::format::record::{one_line, RecordError};
use rerun::blueprint::components::Eye3DKind;
use rerun::blueprint::{
    Blueprint, BlueprintActivation, ContainerLike, Horizontal, Spatial3DView, Tabs, TextLogView,
    TimePanel, TimeSeriesView, Vertical,
};
use rerun::external::re_log_types::BlueprintActivationCommand;
use rerun::external::re_sdk_types::blueprint::archetypes::{EyeControls3D, ViewBlueprint};
use rerun::log::{Chunk, LogMsg, RowId};
use rerun::time::{TimePoint, Timeline};
use rerun::{ApplicationId, EntityPath, RecordingStreamBuilder};

/// The class rerun gives its 3-D views in a blueprint.
const SPATIAL_3D_CLASS: &str = "3D";

/// The rerun blueprint of a layout, on the [`SIM_TIME`] timeline.
pub(super) fn blueprint(layout: &Layout) -> Blueprint {
    fn container(l: &Layout) -> ContainerLike {
        match l {
            Layout::Horizontal(parts) => {
                let shares: Vec<f32> = parts.iter().map(|p| p.1).collect();
                Horizontal::new(parts.iter().map(|p| container(&p.0)))
                    .with_column_shares(shares)
                    .into()
            }
            Layout::Vertical(parts) => {
                let shares: Vec<f32> = parts.iter().map(|p| p.1).collect();
                Vertical::new(parts.iter().map(|p| container(&p.0)))
                    .with_row_shares(shares)
                    .into()
            }
            Layout::Tabs(parts) => Tabs::new(parts.iter().map(container)).into(),
            Layout::View(v) => {
                let contents: Vec<String> =
                    v.contents.iter().map(|c| format!("+ {c}/**")).collect();
                match v.kind {
                    ViewKind::Spatial3D => Spatial3DView::new(v.name.as_str())
                        .with_origin(v.origin.as_str())
                        .with_contents(contents)
                        .into(),
                    ViewKind::TimeSeries => TimeSeriesView::new(v.name.as_str())
                        .with_origin(v.origin.as_str())
                        .with_contents(contents)
                        .into(),
                    ViewKind::TextLog => TextLogView::new(v.name.as_str())
                        .with_origin(v.origin.as_str())
                        .with_contents(contents)
                        .into(),
                }
            }
        }
    }
    // The viewer would otherwise pick the `step` timeline; plots read better in seconds.
    Blueprint::new(container(layout))
        .with_auto_layout(false)
        .with_auto_views(false)
        .with_time_panel(TimePanel::new().with_timeline(SIM_TIME))
}

impl super::RrdStream {
    /// Sends the blueprint if it has not been sent yet, its 3-D views' cameras framing the
    /// scene with the moving bodies at `moving` (the first row's poses; empty when the
    /// recording closes without rows, which frames the still bodies alone).
    pub(super) fn send_blueprint(&mut self, moving: &[Pose]) -> Result<(), RecordError> {
        let Some((app_id, layout)) = self.pending_blueprint.take() else {
            return Ok(());
        };
        let eye = framing_eye(&self.scene_points.placed(moving));
        let (msgs, activation) =
            blueprint_messages(app_id, &layout, eye).map_err(|e| self.rerun_error(e))?;
        self.rec().send_blueprint(msgs, activation);
        Ok(())
    }
}

/// The blueprint store's messages for `layout`, with an `EyeControls3D` property on each
/// 3-D view when `eye` is given, and the command that activates it.
///
/// rerun 0.36's Rust blueprint API has no setter for a view's properties (its
/// `add_property` is crate-private), so the blueprint is rendered into memory, its 3-D
/// views found by their class, and the camera logged into the same store at
/// `view/<id>/EyeControls3D`, where the viewer reads a view's eye from.
fn blueprint_messages(
    app_id: ApplicationId,
    layout: &Layout,
    eye: Option<Eye>,
) -> Result<(Vec<LogMsg>, BlueprintActivationCommand), String> {
    let err = |e: &dyn std::fmt::Display| one_line(e);
    let (mem, storage) = RecordingStreamBuilder::new(app_id)
        .memory()
        .map_err(|e| err(&e))?;
    blueprint(layout)
        .send(
            &mem,
            BlueprintActivation {
                make_active: true,
                make_default: true,
            },
        )
        .map_err(|e| err(&e))?;
    mem.flush_blocking().map_err(|e| err(&e))?;
    let all = storage.take();
    let activation = all
        .iter()
        .find_map(|m| match m {
            LogMsg::BlueprintActivationCommand(c) => Some(c.clone()),
            _ => None,
        })
        .ok_or("the blueprint was not rendered")?;
    let store = activation.blueprint_id.clone();
    let mut msgs: Vec<LogMsg> = all
        .into_iter()
        .filter(|m| !matches!(m, LogMsg::BlueprintActivationCommand(_)) && *m.store_id() == store)
        .collect();
    let Some(eye) = eye else {
        return Ok((msgs, activation));
    };
    let class = ViewBlueprint::descriptor_class_identifier().component;
    let mut views_3d = Vec::new();
    for m in &msgs {
        let LogMsg::ArrowMsg(_, arrow) = m else {
            continue;
        };
        let chunk = Chunk::from_arrow_msg(arrow).map_err(|e| err(&e))?;
        if !chunk.components().contains_component(class) {
            continue;
        }
        if chunk
            .iter_slices::<String>(class)
            .flatten()
            .any(|c| c.as_str() == SPATIAL_3D_CLASS)
        {
            views_3d.push(chunk.entity_path().clone());
        }
    }
    let f = |v: [f64; 3]| v.map(|x| x as f32);
    for view in views_3d {
        let controls = EyeControls3D::new()
            .with_kind(Eye3DKind::Orbital)
            .with_position(f(eye.position_m))
            .with_look_target(f(eye.target_m))
            .with_eye_up(f(eye.up));
        let chunk = Chunk::builder(view.join(&EntityPath::from_single_string("EyeControls3D")))
            .with_archetype(
                RowId::new(),
                TimePoint::default().with(Timeline::new_sequence("blueprint"), 0),
                &controls,
            )
            .build()
            .map_err(|e| err(&e))?;
        msgs.push(LogMsg::ArrowMsg(
            store.clone(),
            chunk.to_arrow_msg().map_err(|e| err(&e))?,
        ));
    }
    Ok((msgs, activation))
}
