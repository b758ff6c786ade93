//! PLY through `ply-rs-bw`: the header says which vertex property is the label and what type it has, and the
//! payload is read into plain vertices, not one map per vertex.

use std::cell::RefCell;
use std::io::BufReader;
use std::path::Path;

use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{Property, PropertyAccess, PropertyAccessResult, PropertyType, ScalarType};

use super::{LABEL_FIELDS, invalid};
use crate::error::Result;

thread_local! {
    /// The label property of the file being read: `PropertyAccess::new` takes no argument to carry it.
    static LABEL: RefCell<String> = const { RefCell::new(String::new()) };
}

/// One vertex: its coordinates and label, each `None` until the payload sets it.
struct Vertex {
    xyz: [Option<f64>; 3],
    label: Option<i64>,
}

impl PropertyAccess for Vertex {
    fn new() -> Self {
        Self {
            xyz: [None; 3],
            label: None,
        }
    }

    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        let axis = match name {
            "x" => Some(0),
            "y" => Some(1),
            "z" => Some(2),
            _ => None,
        };
        if let Some(a) = axis {
            self.xyz[a] = float(&property);
        } else if LABEL.with(|l| *l.borrow() == name) {
            self.label = integer(&property);
        } else {
            return PropertyAccessResult::Ignored;
        }
        PropertyAccessResult::Set
    }
}

fn float(p: &Property) -> Option<f64> {
    match *p {
        Property::Float(v) => Some(v as f64),
        Property::Double(v) => Some(v),
        _ => integer(p).map(|v| v as f64),
    }
}

fn integer(p: &Property) -> Option<i64> {
    Some(match *p {
        Property::Char(v) => v as i64,
        Property::UChar(v) => v as i64,
        Property::Short(v) => v as i64,
        Property::UShort(v) => v as i64,
        Property::Int(v) => v as i64,
        Property::UInt(v) => v as i64,
        _ => return None,
    })
}

type Points = (Vec<[f64; 3]>, Vec<i64>);

/// The vertices of a PLY file with their labels.
pub fn read(path: &Path, bytes: &[u8], label_field: Option<&str>) -> Result<Points> {
    let parser = Parser::<Vertex>::new();
    let mut reader = Reader::new(BufReader::new(bytes));
    let header = parser
        .read_header(&mut reader)
        .map_err(|e| invalid(path, &format!("bad PLY header: {e}")))?;
    let vertex = header
        .elements
        .get("vertex")
        .ok_or_else(|| invalid(path, "the PLY file has no `vertex` element"))?;
    let names: Vec<&str> = vertex.properties.keys().map(String::as_str).collect();
    for axis in ["x", "y", "z"] {
        match vertex.properties.get(axis).map(|p| &p.data_type) {
            Some(PropertyType::Scalar(_)) => {}
            Some(PropertyType::List(..)) => {
                return Err(invalid(
                    path,
                    &format!("vertex property `{axis}` is a list"),
                ));
            }
            None => {
                return Err(invalid(
                    path,
                    &format!("vertices have no `{axis}`; their properties are {names:?}"),
                ));
            }
        }
    }
    let label = match label_field {
        Some(name) => name.to_string(),
        None => LABEL_FIELDS
            .iter()
            .find(|f| vertex.properties.contains_key(**f))
            .map(|f| f.to_string())
            .ok_or_else(|| {
                invalid(
                    path,
                    &format!(
                        "no per-vertex label: none of {LABEL_FIELDS:?} among the vertex properties {names:?}; \
                         name one with --label-field"
                    ),
                )
            })?,
    };
    match vertex.properties.get(&label).map(|p| &p.data_type) {
        Some(PropertyType::Scalar(t)) if !matches!(t, ScalarType::Float | ScalarType::Double) => {}
        Some(other) => {
            return Err(invalid(
                path,
                &format!("label property `{label}` is {other:?}, not an integer"),
            ));
        }
        None => {
            return Err(invalid(
                path,
                &format!("vertices have no property `{label}`; their properties are {names:?}"),
            ));
        }
    }
    LABEL.with(|l| *l.borrow_mut() = label.clone());
    let payload = parser
        .read_payload(&mut reader, &header)
        .map_err(|e| invalid(path, &format!("bad PLY body: {e}")))?;
    let vertices = payload.get("vertex").map(Vec::as_slice).unwrap_or_default();
    let mut points = Vec::with_capacity(vertices.len());
    let mut labels = Vec::with_capacity(vertices.len());
    for (i, v) in vertices.iter().enumerate() {
        let (Some(x), Some(y), Some(z), Some(l)) = (v.xyz[0], v.xyz[1], v.xyz[2], v.label) else {
            return Err(invalid(
                path,
                &format!("vertex {i} lacks x, y, z or `{label}`"),
            ));
        };
        points.push([x, y, z]);
        labels.push(l);
    }
    Ok((points, labels))
}
