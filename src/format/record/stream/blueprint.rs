//! The recording's blueprint: the viewer layout of a [`Layout`] as rerun containers and
//! views.

use crate::format::record::format::SIM_TIME;
use crate::format::record::scene::{Layout, ViewKind};
use rerun::blueprint::{
    Blueprint, ContainerLike, Horizontal, Spatial3DView, Tabs, TextLogView, TimePanel,
    TimeSeriesView, Vertical,
};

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
