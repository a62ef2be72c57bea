//! The model's joint table, as `svasim check` prints it.

use super::num;
use crate::model::{ArmModel, JointKind, LinkId};

impl ArmModel {
    /// A human-readable summary: one line with link/joint counts and total mass, then an
    /// aligned table of every joint (fixed ones included), `-` where the URDF states
    /// nothing. Units are given as "revolute|prismatic" in the header.
    pub fn joint_table(&self) -> String {
        let total: f64 = self
            .links
            .iter()
            .filter_map(|l| l.inertial.as_ref().map(|i| i.mass_kg))
            .sum();
        let mut out = format!(
            "robot {}: {} links, {} joints ({} moving), total mass {} kg\n",
            self.name,
            self.links.len(),
            self.joints.len(),
            self.moving_joints().count(),
            num(total)
        );
        let header = "name type parent→child axis lower(rad|m) upper(rad|m) \
            damping(N·m·s/rad|N·s/m) friction(N·m|N) effort(N·m|N) velocity(rad/s|m/s)";
        let link_name = |id: LinkId| self.links.get(id.0).map_or("?", |l| l.name.as_str());
        let opt = |v: Option<f64>| v.map_or("-".to_string(), num);
        let mut rows: Vec<Vec<String>> = vec![header.split(' ').map(String::from).collect()];
        for j in &self.joints {
            let moving = j.kind != JointKind::Fixed;
            let a = j.axis;
            rows.push(vec![
                j.name.clone(),
                j.kind.as_str().to_string(),
                format!("{}→{}", link_name(j.parent), link_name(j.child)),
                if moving {
                    format!("({} {} {})", num(a.x), num(a.y), num(a.z))
                } else {
                    "-".into()
                },
                opt(j.limit.map(|l| l.lower)),
                opt(j.limit.map(|l| l.upper)),
                opt(moving.then_some(j.damping)),
                opt(moving.then_some(j.friction)),
                opt(j.effort_limit),
                opt(j.velocity_limit),
            ]);
        }
        let mut widths = [0usize; 10];
        for row in &rows {
            for (w, cell) in widths.iter_mut().zip(row) {
                *w = (*w).max(cell.chars().count());
            }
        }
        for row in &rows {
            let line: Vec<String> = row
                .iter()
                .zip(widths)
                // Padded by hand: a format width over 65 535 panics, and a cell's width
                // comes from the file.
                .map(|(cell, w)| {
                    let pad = w.saturating_sub(cell.chars().count());
                    format!("{cell}{}", " ".repeat(pad))
                })
                .collect();
            out.push_str(line.join("  ").trim_end());
            out.push('\n');
        }
        out
    }
}
