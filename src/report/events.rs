//! The verdict of a run as text events on the recording's timeline.

use crate::analysis::metrics::SafetyReport;
use crate::analysis::outcome::RunOutcome;

/// The safety violations of a run as recording events under `<prefix>/safety/violations`:
/// `VERDICT FAIL: <what> = <value> > limit <limit>` at each violation's time (the first
/// occurrence of each check), or one "VERDICT PASS" at the end.
pub fn safety_events(
    report: &crate::analysis::metrics::SafetyReport,
    t_end_s: f64,
    prefix: &str,
) -> Vec<crate::format::record::TextEvent> {
    let entity = if prefix.is_empty() {
        "safety/violations".to_string()
    } else {
        format!("{prefix}/safety/violations")
    };
    if report.pass() {
        return vec![crate::format::record::TextEvent {
            t_s: t_end_s,
            entity_path: entity,
            text: "VERDICT PASS".into(),
            level: "INFO",
        }];
    }
    report
        .all()
        .into_iter()
        .map(|v| crate::format::record::TextEvent {
            t_s: v.t_s,
            entity_path: entity.clone(),
            text: if v.limit.is_finite() {
                format!(
                    "VERDICT FAIL: {} = {:.6} > limit {:.6}",
                    v.what, v.value, v.limit
                )
            } else {
                format!("VERDICT FAIL: {} = {:.6e}", v.what, v.value)
            },
            level: "ERROR",
        })
        .collect()
}

/// The verdict of a run as recording events under `<prefix>/safety/violations`: with a
/// patient, [`safety_events`]; without one, the divergence if the run diverged.
pub fn verdict_events(outcome: &RunOutcome, prefix: &str) -> Vec<crate::format::record::TextEvent> {
    match (&outcome.safety, &outcome.divergence) {
        (Some(r), _) => safety_events(r, outcome.t_end_s, prefix),
        (None, Some(d)) => {
            let r = SafetyReport {
                divergence: Some(d.violation()),
                ..Default::default()
            };
            safety_events(&r, outcome.t_end_s, prefix)
        }
        (None, None) => Vec::new(),
    }
}

/// The faults fired and the protective stop's trip of a run as recording events under
/// `<prefix>/events/faults` and `<prefix>/events/safety_layer` (what the run's own recording gets from
/// the event stream; a comparison's variants are logged with these).
pub fn protection_events(
    scn: &crate::scenario::Scenario,
    outcome: &RunOutcome,
    prefix: &str,
) -> Vec<crate::format::record::TextEvent> {
    let Some(p) = &outcome.protection else {
        return Vec::new();
    };
    let path = |leaf: &str| {
        if prefix.is_empty() {
            format!("{}/{leaf}", super::EVENTS)
        } else {
            format!("{prefix}/{}/{leaf}", super::EVENTS)
        }
    };
    let mut out: Vec<_> = scn
        .faults
        .iter()
        .zip(&p.fired_t_s)
        .enumerate()
        .filter_map(|(i, (f, t))| {
            t.map(|t| crate::format::record::TextEvent {
                t_s: t,
                entity_path: path("faults"),
                text: format!(
                    "fault {i}: {} on joint '{}' (declared t_s = {} s)",
                    f.kind.describe(),
                    f.joint_name,
                    f.t_s
                ),
                level: "WARN",
            })
        })
        .collect();
    out.extend(p.trip.iter().map(|t| crate::format::record::TextEvent {
        t_s: t.t_s,
        entity_path: path("safety_layer"),
        text: t.text.clone(),
        level: "ERROR",
    }));
    out
}
