//! The recording's blueprint: the viewer layout of a [`Layout`] as rerun containers and
//! views.

use crate::format::record::format::SIM_TIME;
use crate::format::record::scene::{Eye, Layout, ViewKind};
use crate::format::record::{one_line, RecordError};
use rerun::blueprint::components::{Corner2D, Eye3DKind, PanelState};
use rerun::blueprint::{
    Blueprint, BlueprintActivation, BlueprintPanel, ContainerLike, Horizontal, SelectionPanel,
    Spatial3DView, Tabs, TextLogView, TimePanel, TimeSeriesView, Vertical,
};
use rerun::external::re_log_types::BlueprintActivationCommand;
use rerun::external::re_sdk_types::blueprint::archetypes::{
    EyeControls3D, PlotLegend, TimeAxis, ViewBlueprint,
};
use rerun::external::re_sdk_types::datatypes::{TimeInt, TimeRange, TimeRangeBoundary};
use rerun::log::{Chunk, LogMsg, RowId};
use rerun::time::{TimePoint, Timeline};
use rerun::{ApplicationId, AsComponents, EntityPath, RecordingStreamBuilder};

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
    // The blueprint and selection panels and the time panel's stream tree are for finding
    // things in a recording whose layout one makes oneself; collapsed, they leave the
    // window's width and height to the 3-D view and the plots (a click opens them).
    Blueprint::new(container(layout))
        .with_auto_layout(false)
        .with_auto_views(false)
        .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
        .with_time_panel(
            TimePanel::new()
                .with_timeline(SIM_TIME)
                .with_state(PanelState::Collapsed),
        )
}

impl super::RrdStream {
    /// Sends the blueprint if it has not been sent yet, its 3-D views' cameras at the
    /// framing found at the first row and, if `span_s` (the time the rows cover) is known,
    /// each plot's time axis made long enough for its legend to sit right of the data.
    pub(super) fn send_blueprint(&mut self, span_s: Option<[f64; 2]>) -> Result<(), RecordError> {
        let Some((app_id, layout)) = self.pending_blueprint.take() else {
            return Ok(());
        };
        let axes: Vec<(String, [f64; 2])> = match span_s {
            Some([t0, t1]) if t1 > t0 && self.sequence_timeline.is_none() => self
                .legends
                .iter()
                .map(|l| (l.title.clone(), [t0, l.axis_end_s(t0, t1)]))
                .collect(),
            _ => Vec::new(),
        };
        let (msgs, activation) = blueprint_messages(app_id, &layout, self.eye, &axes)
            .map_err(|e| self.rerun_error(e))?;
        self.rec().send_blueprint(msgs, activation);
        Ok(())
    }
}

/// The blueprint store's messages for `layout`, with an `EyeControls3D` property on each
/// 3-D view when `eye` is given, and on each time-series view named in `axes` its time
/// axis over that range (s) and its legend top right; and the command that activates it.
///
/// rerun 0.36's Rust blueprint API has no setter for a view's properties (its
/// `add_property` is crate-private), so the blueprint is rendered into memory, its views
/// found by their class and title, and the properties logged into the same store at
/// `view/<id>/EyeControls3D`, `view/<id>/TimeAxis` and `view/<id>/PlotLegend`, where the
/// viewer reads them.
fn blueprint_messages(
    app_id: ApplicationId,
    layout: &Layout,
    eye: Option<Eye>,
    axes: &[(String, [f64; 2])],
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
    let (class, name) = (
        ViewBlueprint::descriptor_class_identifier().component,
        ViewBlueprint::descriptor_display_name().component,
    );
    // Each view's blueprint entity, class and title.
    let mut views = Vec::new();
    for m in &msgs {
        let LogMsg::ArrowMsg(_, arrow) = m else {
            continue;
        };
        let chunk = Chunk::from_arrow_msg(arrow).map_err(|e| err(&e))?;
        if !chunk.components().contains_component(class) {
            continue;
        }
        let first = |c| {
            chunk
                .iter_slices::<String>(c)
                .flatten()
                .next()
                .map(|s| s.to_string())
                .unwrap_or_default()
        };
        views.push((chunk.entity_path().clone(), first(class), first(name)));
    }
    let mut property = |view: &EntityPath, what: &str, archetype: &dyn AsComponents| {
        let chunk = Chunk::builder(view.join(&EntityPath::from_single_string(what)))
            .with_archetype(
                RowId::new(),
                TimePoint::default().with(Timeline::new_sequence("blueprint"), 0),
                archetype,
            )
            .build()
            .map_err(|e| err(&e))?;
        msgs.push(LogMsg::ArrowMsg(
            store.clone(),
            chunk.to_arrow_msg().map_err(|e| err(&e))?,
        ));
        Ok::<(), String>(())
    };
    let f = |v: [f64; 3]| v.map(|x| x as f32);
    for (view, class, title) in &views {
        if let (Some(eye), SPATIAL_3D_CLASS) = (eye, class.as_str()) {
            let controls = EyeControls3D::new()
                .with_kind(Eye3DKind::Orbital)
                .with_position(f(eye.position_m))
                .with_look_target(f(eye.target_m))
                .with_eye_up(f(eye.up));
            property(view, "EyeControls3D", &controls)?;
        }
        if let Some((_, [t0, t1])) = axes.iter().find(|(t, _)| t == title) {
            let ns = |t: f64| TimeRangeBoundary::Absolute(TimeInt((t * 1e9).round() as i64));
            let range = TimeRange {
                start: ns(*t0),
                end: ns(*t1),
            };
            property(view, "TimeAxis", &TimeAxis::new().with_view_range(range))?;
            property(
                view,
                "PlotLegend",
                &PlotLegend::new().with_corner(Corner2D::RightTop),
            )?;
        }
    }
    Ok((msgs, activation))
}
