//! Where each plot's legend goes: to the right of the data, in room made for it.
//!
//! The viewer (rerun 0.36) draws a plot's legend inside the plot, in a corner, on an opaque
//! frame: the lines and the grid under it are not drawn. In `exo4_hold` the legend of three
//! joints' speeds (six `<joint>.<quantity>` labels), top left, hid the first 0.9 s of the
//! lines below it, which looked like data missing from the recording. A legend can only sit
//! in one of four corners, so instead of moving it about, each plot's time axis is made to
//! end past the run by as much as the legend is wide: the legend sits top right, over time
//! no row reaches. Its width is estimated from the longest label of the plot and the plot's
//! width in a window [`WINDOW_PX`] wide; in a wider window the legend takes less than the
//! room made for it.

use crate::format::record::scene::{Layout, ViewKind};

/// The viewer window width the room for the legends is made for, px (a laptop screen's
/// browser or viewer window; rrd-snapshot's).
const WINDOW_PX: f64 = 1600.0;

/// What a legend is wide, measured in rerun 0.36's web viewer at its default scale: 6.4 px
/// per character of the longest label and 40 px for the colour dot, the gap and the
/// frame's margins (29 characters: 226 px).
const CHAR_PX: f64 = 6.4;
const LEGEND_PAD_PX: f64 = 40.0;

/// What a plot loses in width to its value axis (tick labels) and margins, px.
const VALUE_AXIS_PX: f64 = 50.0;

/// The legend never takes more than this share of a plot's time axis.
const MAX_SHARE: f64 = 0.5;

/// The share of a plot's width the legend of these labels takes in a plot `plot_px` wide
/// (capped at [`MAX_SHARE`]).
fn legend_share(labels: &[&str], plot_px: f64) -> f64 {
    let chars = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0);
    let legend_px = CHAR_PX * chars as f64 + LEGEND_PAD_PX;
    (legend_px / (plot_px - VALUE_AXIS_PX).max(1.0)).min(MAX_SHARE)
}

/// The legend of one plot: the share of the plot's width it takes.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Legend {
    /// The plot's title.
    pub(super) title: String,
    /// The share of the plot's width the legend covers, 0…[`MAX_SHARE`].
    pub(super) share: f64,
}

impl Legend {
    /// The time the plot's axis ends at for rows from `t0_s` to `t1_s`: far enough past
    /// `t1_s` for the legend to fit right of the last row.
    pub(super) fn axis_end_s(&self, t0_s: f64, t1_s: f64) -> f64 {
        t1_s + (t1_s - t0_s) * self.share / (1.0 - self.share)
    }
}

/// The legend of every time-series view of `layout`, from the labels of the series each
/// shows (`series`: canonical entity path and label).
pub(super) fn legends(layout: &Layout, series: &[(String, String)]) -> Vec<Legend> {
    let mut out = Vec::new();
    // (layout, share of the window's width)
    let mut stack = vec![(layout, 1.0)];
    while let Some((l, width)) = stack.pop() {
        match l {
            Layout::Horizontal(parts) => {
                let total: f64 = parts.iter().map(|p| f64::from(p.1)).sum();
                stack.extend(
                    parts
                        .iter()
                        .map(|p| (&p.0, width * f64::from(p.1) / total.max(f64::MIN_POSITIVE))),
                );
            }
            Layout::Vertical(parts) => stack.extend(parts.iter().map(|p| (&p.0, width))),
            Layout::Tabs(parts) => stack.extend(parts.iter().map(|p| (p, width))),
            Layout::View(v) if v.kind == ViewKind::TimeSeries => {
                let labels: Vec<&str> = series
                    .iter()
                    .filter(|(e, _)| {
                        v.contents.iter().any(|c| {
                            let c = c.trim_end_matches('/');
                            e.as_str() == c || e.starts_with(&format!("{c}/"))
                        })
                    })
                    .map(|(_, label)| label.as_str())
                    .collect();
                if !labels.is_empty() {
                    out.push(Legend {
                        title: v.name.clone(),
                        share: legend_share(&labels, WINDOW_PX * width),
                    });
                }
            }
            Layout::View(_) => {}
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::format::record::scene::View;

    #[test]
    fn the_measured_legend_of_the_six_joint_arm_takes_a_third_of_its_plot() {
        // The JACO2's speeds legend in a 1600 px window, its plot 1/2.2 of the width: the
        // legend measured 226 px of the plot's 677 px of time axis.
        let label = "j2n6s300_joint_1.omega1_rad_s";
        let share = legend_share(&[label, "j2n6s300_joint_1.tau_nm"], 1600.0 / 2.2);
        assert!((share - 226.0 / 677.3).abs() < 1e-3, "{share}");
        // Room for it: a 1 s run's axis ends where the legend's left edge is at 1 s.
        let l = Legend {
            title: String::new(),
            share,
        };
        let end = l.axis_end_s(0.0, 1.0);
        assert!(((end - 1.0) / end - share).abs() < 1e-12);
    }

    #[test]
    fn each_plot_gets_the_legend_of_its_own_series_and_width() {
        let plot = |name: &str, contents: &[&str]| {
            Layout::View(View {
                kind: ViewKind::TimeSeries,
                name: name.into(),
                origin: "/".into(),
                contents: contents.iter().map(|c| c.to_string()).collect(),
            })
        };
        let layout = Layout::Horizontal(vec![
            (plot("wide", &["/a"]), 3.0),
            (
                Layout::Vertical(vec![
                    (plot("narrow", &["/b"]), 1.0),
                    (plot("none", &["/c"]), 1.0),
                ]),
                1.0,
            ),
        ]);
        let series = [
            ("/a/x".to_string(), "a.x".to_string()),
            ("/a/yy".to_string(), "a.yy".to_string()),
            ("/b".to_string(), "b".to_string()),
            ("/bb".to_string(), "not under /b".repeat(10)),
        ];
        let mut got = legends(&layout, &series);
        got.sort_by(|a, b| a.title.cmp(&b.title));
        assert_eq!(got.len(), 2, "a plot with no series has no legend: {got:?}");
        assert_eq!(got[0].title, "narrow");
        assert_eq!(got[0].share, legend_share(&["b"], 400.0));
        assert_eq!(got[1].title, "wide");
        assert_eq!(got[1].share, legend_share(&["a.yy"], 1200.0));
    }
}
