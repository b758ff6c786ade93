//! Building a synthetic object from boxes, and writing it in the PartNet-Mobility folder format.

use std::fmt::Write;
use std::path::Path;

use nalgebra::{Point3, Vector3};

use super::Category;
use crate::asset::{JointKind, META_FILE, SEMANTICS_FILE, TriMesh, URDF_FILE};
use crate::atomic::write_atomic;
use crate::error::{Error, Result};

/// A closed box between two corners, in metres.
pub fn cuboid(min: [f64; 3], max: [f64; 3]) -> TriMesh {
    let (a, b) = (Vector3::from(min), Vector3::from(max));
    TriMesh::cuboid(Point3::from((a + b) / 2.0), (b - a).abs() / 2.0)
}

/// Several boxes as one mesh.
pub fn boxes(parts: &[([f64; 3], [f64; 3])]) -> TriMesh {
    let mut mesh = TriMesh::default();
    for &(min, max) in parts {
        mesh.merge(&cuboid(min, max));
    }
    mesh
}

/// Bumped whenever the generator's output for a given (category, index, seed) changes, so that objects an
/// earlier version wrote into a data folder are written again rather than kept. 2: objects face −x, as
/// PartNet-Mobility's do, and the real categories joined the paper's six. 3: chairs, and the stapler's top arm
/// as its `lid`. 4: faucet switches turn about the vertical, as PartNet-Mobility's mostly do, and a camera's lens
/// may carry a cap (`lid`). 5: a box's flaps may fold in two leaves, the outer hanging from the inner.
pub const GENERATOR_VERSION: u32 = 5;

/// Whether `dir` holds a whole object written by this version of the generator: its URDF (written last) and
/// the `generator_version` of its `meta.json` (none before version 2 wrote one).
pub fn is_current(dir: &Path) -> bool {
    let version = || -> Option<u64> {
        let text = std::fs::read_to_string(dir.join(META_FILE)).ok()?;
        let meta: serde_json::Value = serde_json::from_str(&text).ok()?;
        meta.get("generator_version")?.as_u64()
    };
    dir.join(URDF_FILE).exists() && version() == Some(u64::from(GENERATOR_VERSION))
}

#[derive(Debug, Clone)]
pub struct SyntheticLink {
    pub part_name: String,
    /// The semantics word: `heavy` for the body, `slider`, `hinge`, or `static` for fixed parts.
    pub word: &'static str,
    /// Geometry in the object frame, at rest.
    pub mesh: TriMesh,
    /// The link frame's origin in the object frame: the joint's axis point.
    pub frame: Vector3<f64>,
}

/// How a new part is joined to its parent: a joint whose axis passes through `anchor`, with limits from 0.
#[derive(Debug, Clone, Copy)]
pub struct Mount {
    pub kind: JointKind,
    pub anchor: [f64; 3],
    pub axis: [f64; 3],
    pub limits: Option<(f64, f64)>,
}

impl Mount {
    pub fn prismatic(anchor: [f64; 3], axis: [f64; 3], travel: f64) -> Self {
        Self {
            kind: JointKind::Prismatic,
            anchor,
            axis,
            limits: Some((0.0, travel)),
        }
    }
    pub fn revolute(anchor: [f64; 3], axis: [f64; 3], upper: f64) -> Self {
        Self {
            kind: JointKind::Revolute,
            anchor,
            axis,
            limits: Some((0.0, upper)),
        }
    }
    /// A hinge without limits (a knob, a cap, a rotor): no state target.
    pub fn continuous(anchor: [f64; 3], axis: [f64; 3]) -> Self {
        Self {
            kind: JointKind::Continuous,
            anchor,
            axis,
            limits: None,
        }
    }
    pub fn fixed(anchor: [f64; 3]) -> Self {
        Self {
            kind: JointKind::Fixed,
            anchor,
            axis: [1.0, 0.0, 0.0],
            limits: None,
        }
    }
}

#[derive(Debug, Clone)]
pub struct SyntheticJoint {
    pub kind: JointKind,
    pub parent: usize,
    pub child: usize,
    pub axis: Vector3<f64>,
    pub limits: Option<(f64, f64)>,
}

/// A generated object, kept in memory until written.
#[derive(Debug, Clone)]
pub struct SyntheticObject {
    pub id: String,
    /// `None` for an object that is not one of the generator's (a decomposed scan).
    pub category: Option<Category>,
    pub links: Vec<SyntheticLink>,
    pub joints: Vec<SyntheticJoint>,
    /// Each link's mesh also as its `<collision>`, for a simulator (the generator's objects are only sampled).
    pub collision: bool,
}

impl SyntheticObject {
    /// An object holding only its root body, which is fixed to the empty `base` frame.
    pub fn new(id: String, category: Category, body_name: &str, body: TriMesh) -> Self {
        Self {
            category: Some(category),
            ..Self::without_category(id, body_name, body)
        }
    }

    /// [`new`](Self::new) for an object of no generator category: its `meta.json` says `Unknown`.
    pub fn without_category(id: String, body_name: &str, body: TriMesh) -> Self {
        Self {
            id,
            category: None,
            collision: false,
            links: vec![SyntheticLink {
                part_name: body_name.to_string(),
                word: "heavy",
                mesh: body,
                frame: Vector3::zeros(),
            }],
            joints: Vec::new(),
        }
    }

    /// Adds a part under `parent`, joined by `mount`; returns its link index.
    pub fn add(&mut self, parent: usize, part_name: &str, mount: Mount, mesh: TriMesh) -> usize {
        let Mount {
            kind,
            anchor,
            axis,
            limits,
        } = mount;
        let word = match kind {
            JointKind::Prismatic => "slider",
            JointKind::Revolute | JointKind::Continuous => "hinge",
            JointKind::Fixed => "static",
        };
        self.links.push(SyntheticLink {
            part_name: part_name.to_string(),
            word,
            mesh,
            frame: Vector3::from(anchor),
        });
        let child = self.links.len() - 1;
        self.joints.push(SyntheticJoint {
            kind,
            parent,
            child,
            axis: Vector3::from(axis),
            limits,
        });
        child
    }

    /// Turns the whole object half a turn about z, so that a front built facing +x faces −x, as
    /// PartNet-Mobility's objects do once their root joint has turned them z-up (their drawers slide out along
    /// −x).
    pub fn face_negative_x(&mut self) {
        let turn = |v: &mut Vector3<f64>| {
            v.x = -v.x;
            v.y = -v.y;
        };
        for link in &mut self.links {
            for p in &mut link.mesh.vertices {
                turn(&mut p.coords);
            }
            turn(&mut link.frame);
        }
        for joint in &mut self.joints {
            turn(&mut joint.axis);
        }
    }

    pub fn count(&self, kind: JointKind) -> usize {
        self.joints.iter().filter(|j| j.kind == kind).count()
    }

    /// `mobility.urdf` text in PartNet-Mobility's style: an empty `base`, `link_k` and `joint_k`, the root joined
    /// to `base` by a fixed joint, joint origins on the axis and visual origins their negation, and `<limit>`
    /// with `lower`/`upper` only.
    pub fn urdf(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "<?xml version=\"1.0\" ?>\n<robot name=\"{}\">", self.id);
        let _ = writeln!(s, "\t<link name=\"base\"/>");
        for (i, link) in self.links.iter().enumerate() {
            let o = -link.frame + nalgebra::Vector3::repeat(0.0);
            let geometry = format!(
                "\t\t\t<origin xyz=\"{} {} {}\"/>\n\t\t\t<geometry>\n\t\t\t\t<mesh filename=\"textured_objs/link_{i}.obj\"/>\n\t\t\t</geometry>",
                o.x, o.y, o.z
            );
            let collision = if self.collision {
                format!("\n\t\t<collision>\n{geometry}\n\t\t</collision>")
            } else {
                String::new()
            };
            let _ = writeln!(
                s,
                "\t<link name=\"link_{i}\">\n\t\t<visual name=\"{}\">\n{geometry}\n\t\t</visual>{collision}\n\t</link>",
                link.part_name
            );
        }
        let _ = writeln!(
            s,
            "\t<joint name=\"joint_0\" type=\"fixed\">\n\t\t<origin xyz=\"0 0 0\"/>\n\t\t<child link=\"link_0\"/>\n\t\t<parent link=\"base\"/>\n\t</joint>"
        );
        for (k, joint) in self.joints.iter().enumerate() {
            let o = self.links[joint.child].frame - self.links[joint.parent].frame;
            let a = joint.axis;
            let _ = write!(
                s,
                "\t<joint name=\"joint_{}\" type=\"{}\">\n\t\t<origin xyz=\"{} {} {}\"/>\n\t\t<axis xyz=\"{} {} {}\"/>\n\t\t<child link=\"link_{}\"/>\n\t\t<parent link=\"link_{}\"/>\n",
                k + 1,
                joint.kind.as_str(),
                o.x,
                o.y,
                o.z,
                a.x,
                a.y,
                a.z,
                joint.child,
                joint.parent
            );
            if let Some((lo, hi)) = joint.limits {
                let _ = writeln!(s, "\t\t<limit lower=\"{lo}\" upper=\"{hi}\"/>");
            }
            let _ = writeln!(s, "\t</joint>");
        }
        s.push_str("</robot>\n");
        s
    }

    pub fn semantics(&self) -> String {
        self.links
            .iter()
            .enumerate()
            .map(|(i, l)| format!("link_{i} {} {}\n", l.word, l.part_name))
            .collect()
    }

    pub fn meta(&self) -> String {
        serde_json::json!({
            "model_cat": self.category.map_or(crate::asset::UNKNOWN_CATEGORY, |c| c.meta_name()),
            "anno_id": self.id,
            "source": "artigraph synthetic generator",
            "generator_version": GENERATOR_VERSION,
            "units": "metres",
        })
        .to_string()
    }

    /// Writes `root/<id>/`. The folder is built under a hidden name and renamed into place, so a kill leaves
    /// either a whole object or none; an existing whole object of this generator version is kept (generation
    /// resumes), and one an earlier version wrote is replaced.
    pub fn write(&self, root: &Path) -> Result<()> {
        if is_current(&root.join(&self.id)) {
            return Ok(());
        }
        self.write_folder(&root.join(&self.id), &self.meta())
    }

    /// Writes the object into `dir` with `meta` as its `meta.json`, replacing what is there. The folder is
    /// built under a hidden sibling name and renamed into place.
    pub fn write_folder(&self, dir: &Path, meta: &str) -> Result<()> {
        let name = dir
            .file_name()
            .map_or_else(|| self.id.clone(), |n| n.to_string_lossy().into_owned());
        let tmp = dir.with_file_name(format!(".{name}.partial"));
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
        }
        for (i, link) in self.links.iter().enumerate() {
            let path = tmp.join("textured_objs").join(format!("link_{i}.obj"));
            write_atomic(&path, link.mesh.to_obj_string().as_bytes())?;
        }
        write_atomic(&tmp.join(SEMANTICS_FILE), self.semantics().as_bytes())?;
        write_atomic(&tmp.join(META_FILE), meta.as_bytes())?;
        write_atomic(&tmp.join(URDF_FILE), self.urdf().as_bytes())?;
        if dir.exists() {
            std::fs::remove_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        }
        std::fs::rename(&tmp, dir).map_err(|e| Error::io(dir, e))
    }
}

/// A round bar or can: `sides` flat faces about an axis along x, y or z (`axis` 0, 1, 2), from `from` to `to`
/// along it, with radius `r0` at `from` and `r1` at `to` (a taper), centred on `centre`'s other two
/// coordinates. `caps` closes the start and the end.
pub fn prism(
    axis: usize,
    centre: [f64; 3],
    span: [f64; 2],
    radius: [f64; 2],
    sides: usize,
    caps: [bool; 2],
) -> TriMesh {
    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
    let sides = sides.max(3);
    let mut mesh = TriMesh::default();
    for end in 0..2 {
        for k in 0..sides {
            let a = std::f64::consts::TAU * k as f64 / sides as f64;
            let mut p = centre;
            p[axis] = span[end];
            p[u] += radius[end] * a.cos();
            p[v] += radius[end] * a.sin();
            mesh.vertices.push(Point3::from(p));
        }
    }
    let n = sides as u32;
    for k in 0..n {
        let k1 = (k + 1) % n;
        mesh.triangles.push([k, k1, n + k1]);
        mesh.triangles.push([k, n + k1, n + k]);
    }
    for (end, &cap) in caps.iter().enumerate() {
        if cap {
            let mut c = centre;
            c[axis] = span[end];
            mesh.vertices.push(Point3::from(c));
            let hub = mesh.vertices.len() as u32 - 1;
            let ring = end as u32 * n;
            for k in 0..n {
                let (a, b) = (ring + k, ring + (k + 1) % n);
                mesh.triangles
                    .push(if end == 0 { [hub, b, a] } else { [hub, a, b] });
            }
        }
    }
    mesh
}
