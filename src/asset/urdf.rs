//! URDF text to the object model, through urdf-rs.

use std::path::Path;

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

use super::object::{Joint, JointKind, Limits, Link, MeshRef};
use crate::error::{Error, Result};

/// Adds `effort="0"` and `velocity="0"` to every `<limit>` tag that lacks them.
///
/// PartNet-Mobility writes `<limit lower=.. upper=..>` only; urdf-rs 0.10 requires `velocity` and rejects such
/// files. Neither value matters to kinematics.
pub fn supply_limit_attributes(xml: &str) -> String {
    let mut out = String::with_capacity(xml.len() + 64);
    let mut rest = xml;
    while let Some(start) = rest.find("<limit") {
        let after = &rest[start + "<limit".len()..];
        // Only the tag itself, not e.g. `<limits>`.
        if !after.starts_with(|c: char| c.is_whitespace() || c == '/' || c == '>') {
            out.push_str(&rest[..start + "<limit".len()]);
            rest = after;
            continue;
        }
        let Some(end) = after.find('>') else { break };
        let mut tag_end = end;
        if after[..end].ends_with('/') {
            tag_end -= 1;
        }
        let attrs = &after[..tag_end];
        out.push_str(&rest[..start + "<limit".len()]);
        out.push_str(attrs);
        for name in ["effort", "velocity"] {
            if !has_attribute(attrs, name) {
                out.push_str(&format!(" {name}=\"0\""));
            }
        }
        rest = &after[tag_end..];
    }
    out.push_str(rest);
    out
}

fn has_attribute(attrs: &str, name: &str) -> bool {
    attrs.match_indices(name).any(|(i, _)| {
        let before_ok = attrs[..i].ends_with(char::is_whitespace);
        let after = attrs[i + name.len()..].trim_start();
        before_ok && after.starts_with('=')
    })
}

/// Parses URDF text into links and joints. Mesh paths are resolved against `dir`; `path` names the file in errors.
pub fn parse_urdf(path: &Path, dir: &Path, xml: &str) -> Result<(Vec<Link>, Vec<Joint>)> {
    let robot =
        urdf_rs::read_from_string(&supply_limit_attributes(xml)).map_err(|e| Error::Urdf {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
    let mut links = Vec::with_capacity(robot.links.len());
    for link in &robot.links {
        let mut meshes = Vec::new();
        for visual in &link.visual {
            match &visual.geometry {
                urdf_rs::Geometry::Mesh { filename, scale } => {
                    let file = filename.strip_prefix("file://").unwrap_or(filename);
                    if file.starts_with("package://") {
                        return Err(Error::Link {
                            path: path.to_path_buf(),
                            link: link.name.clone(),
                            problem: format!(
                                "mesh `{file}` uses a ROS package path, which needs ROS to resolve"
                            ),
                        });
                    }
                    meshes.push(MeshRef {
                        path: dir.join(file),
                        origin: pose(&visual.origin),
                        scale: scale.map_or(Vector3::repeat(1.0), |s| Vector3::from(s.0)),
                    });
                }
                other => {
                    return Err(Error::Link {
                        path: path.to_path_buf(),
                        link: link.name.clone(),
                        problem: format!(
                            "visual geometry {:?} is not a mesh; only OBJ meshes are supported",
                            std::mem::discriminant(other)
                        ),
                    });
                }
            }
        }
        links.push(Link {
            name: link.name.clone(),
            part_name: None,
            meshes,
        });
    }
    let mut joints = Vec::with_capacity(robot.joints.len());
    for joint in &robot.joints {
        let kind = match joint.joint_type {
            urdf_rs::JointType::Prismatic => JointKind::Prismatic,
            urdf_rs::JointType::Revolute => JointKind::Revolute,
            urdf_rs::JointType::Continuous => JointKind::Continuous,
            urdf_rs::JointType::Fixed => JointKind::Fixed,
            ref other => {
                return Err(Error::UnsupportedJoint {
                    path: path.to_path_buf(),
                    joint: joint.name.clone(),
                    kind: format!("{other:?}").to_lowercase(),
                });
            }
        };
        let axis = Vector3::from(joint.axis.xyz.0);
        if !axis.iter().all(|v| v.is_finite()) {
            return Err(Error::NonFinite {
                path: path.to_path_buf(),
                item: format!("joint `{}` axis", joint.name),
            });
        }
        let axis = Unit::try_new(axis, 1e-12).ok_or_else(|| Error::ZeroAxis {
            path: path.to_path_buf(),
            joint: joint.name.clone(),
        })?;
        let limits = match kind {
            JointKind::Prismatic | JointKind::Revolute => Some(Limits {
                lower: joint.limit.lower,
                upper: joint.limit.upper,
            }),
            _ => None,
        };
        joints.push(Joint {
            name: joint.name.clone(),
            kind,
            parent: joint.parent.link.clone(),
            child: joint.child.link.clone(),
            origin: pose(&joint.origin),
            axis,
            limits,
        });
    }
    Ok((links, joints))
}

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = p.xyz.0;
    let [r, pi, ya] = p.rpy.0;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, pi, ya),
    )
}
