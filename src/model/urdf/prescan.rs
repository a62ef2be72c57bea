//! The light scan of the raw XML that comes before urdf-rs: urdf-rs rejects unknown joint
//! types with a serde message that does not say which joint, and it cannot tell a missing
//! `<limit>` from an all-zero one, so the root element, each joint's name and type and
//! whether it has a `<limit>` are read from the text first.

use super::{invalid, joint_el, ModelError, SUPPORTED};
use std::path::Path;

/// The joints the scan found, after checking that the root element is `<robot>` and that
/// every joint has a type svasim supports.
pub(super) fn prescan(text: &str, source: &Path) -> Result<Vec<ScannedJoint>, ModelError> {
    let (root_tag, scanned) = scan_joints(text);
    if let Some(tag) = root_tag.filter(|t| t != "robot") {
        return Err(ModelError::Parse {
            file: source.to_path_buf(),
            reason: format!("the root element is <{tag}>, not <robot>"),
        });
    }
    for s in &scanned {
        match s.kind.as_deref() {
            Some("revolute" | "continuous" | "prismatic" | "fixed") => {}
            Some(t) => {
                return Err(invalid(
                    source,
                    joint_el(&s.name),
                    format!("unsupported joint type '{t}' ({SUPPORTED})"),
                ))
            }
            None => {
                return Err(invalid(
                    source,
                    joint_el(&s.name),
                    "no type attribute".into(),
                ))
            }
        }
    }
    Ok(scanned)
}

/// What the pre-scan learns about one `<joint>` directly under `<robot>`.
pub(super) struct ScannedJoint {
    pub(super) name: String,
    pub(super) kind: Option<String>,
    pub(super) has_limit: bool,
}

/// A deliberately small tag scanner: it only needs the root element's name, joint names,
/// types and whether a `<limit>` child exists. Joints nested deeper (e.g. inside `<transmission>`) are not
/// URDF joints and are skipped. Malformed text just yields fewer entries; urdf-rs then
/// reports the real parse error.
fn scan_joints(text: &str) -> (Option<String>, Vec<ScannedJoint>) {
    let mut root = None;
    let mut out: Vec<ScannedJoint> = Vec::new();
    let (mut depth, mut in_joint) = (0usize, false);
    let mut rest = text;
    while let Some(start) = rest.find('<') {
        rest = &rest[start..];
        let skip = [
            ("<!--", "-->"),
            ("<![CDATA[", "]]>"),
            ("<?", "?>"),
            ("<!", ">"),
        ]
        .into_iter()
        .find(|(open, _)| rest.starts_with(open));
        if let Some((_, close)) = skip {
            match rest.find(close) {
                Some(i) => rest = &rest[i + close.len()..],
                None => break,
            }
            continue;
        }
        let mut quote = None;
        let mut end = None;
        for (i, c) in rest.char_indices().skip(1) {
            match quote {
                Some(q) if c == q => quote = None,
                Some(_) => {}
                None if c == '"' || c == '\'' => quote = Some(c),
                None if c == '>' => {
                    end = Some(i);
                    break;
                }
                None => {}
            }
        }
        let Some(end) = end else { break };
        let tag = &rest[1..end];
        rest = &rest[end + 1..];
        if tag.starts_with('/') {
            depth = depth.saturating_sub(1);
            continue;
        }
        let self_closing = tag.ends_with('/');
        let tag = tag.trim_end_matches('/');
        let name = tag.split_whitespace().next().unwrap_or("");
        if depth == 0 && root.is_none() {
            root = Some(name.to_string());
        } else if depth == 1 {
            in_joint = name == "joint";
            if in_joint {
                let attr = |k: &str| attrs(tag).find(|(key, _)| *key == k).map(|(_, v)| v);
                out.push(ScannedJoint {
                    name: attr("name").unwrap_or("?").to_string(),
                    kind: attr("type").map(str::to_string),
                    has_limit: false,
                });
            }
        } else if depth == 2 && in_joint && name == "limit" {
            if let Some(j) = out.last_mut() {
                j.has_limit = true;
            }
        }
        if !self_closing {
            depth += 1;
        }
    }
    (root, out)
}

/// `key="value"` pairs of a start tag's text (element name first, then attributes).
fn attrs(tag: &str) -> impl Iterator<Item = (&str, &str)> {
    let mut s = tag.trim_start_matches(|c: char| !c.is_whitespace());
    std::iter::from_fn(move || {
        let eq = s.find('=')?;
        let key = s[..eq].trim();
        let v = s[eq + 1..].trim_start();
        let q = v.chars().next().filter(|c| *c == '"' || *c == '\'')?;
        let v = &v[1..];
        let end = v.find(q)?;
        s = &v[end + 1..];
        Some((key, &v[..end]))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scanner_ignores_comments_and_transmission_joints() {
        let text = r#"<?xml version="1.0"?><!-- <joint name="c" type="bad"> -->
            <robot name="t"><joint name='j' type = 'revolute'><limit lower="0"/></joint>
            <transmission name="tr"><joint name="j"><hardwareInterface>x</hardwareInterface>
            </joint></transmission><joint name="k" type="fixed"/></robot>"#;
        let (root, s) = scan_joints(text);
        assert_eq!(root.as_deref(), Some("robot"));
        let got: Vec<_> = s
            .iter()
            .map(|j| (j.name.as_str(), j.kind.as_deref(), j.has_limit))
            .collect();
        assert_eq!(
            got,
            [("j", Some("revolute"), true), ("k", Some("fixed"), false)]
        );
    }
}
