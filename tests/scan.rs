//! The scan reader of `decompose`: PLY in ASCII and binary with every integer label type and each label field
//! name, text lines, and one clear error naming the file for each bad file.

use std::path::{Path, PathBuf};

use artigraph::scan::{Scan, Up};

const POINTS: [([f64; 3], i64); 4] = [
    ([0.0, 0.0, 0.0], 3),
    ([1.0, 0.0, 0.5], 13),
    ([0.0, 2.0, 0.25], 3),
    ([0.5, 0.5, -1.0], 23),
];

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

fn ascii_ply(label_type: &str, field: &str, count: usize, rows: &[String]) -> String {
    let mut s = format!(
        "ply\nformat ascii 1.0\ncomment made by a test\nelement vertex {count}\nproperty float x\nproperty float y\n\
         property float z\nproperty {label_type} {field}\nproperty uchar red\nend_header\n"
    );
    for r in rows {
        s.push_str(r);
        s.push('\n');
    }
    s
}

fn rows(points: &[([f64; 3], i64)]) -> Vec<String> {
    points
        .iter()
        .map(|(p, l)| format!("{} {} {} {l} 200", p[0], p[1], p[2]))
        .collect()
}

/// A binary little-endian PLY: double coordinates, then a label of `label_type` written by `put`.
fn binary_ply(label_type: &str, put: impl Fn(i64, &mut Vec<u8>)) -> Vec<u8> {
    let mut bytes = format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex {}\nproperty double x\nproperty double y\n\
         property double z\nproperty {label_type} label\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n",
        POINTS.len()
    )
    .into_bytes();
    for (p, l) in POINTS {
        for v in p {
            bytes.extend(v.to_le_bytes());
        }
        put(l, &mut bytes);
    }
    bytes
}

fn assert_points(scan: &Scan) {
    assert_eq!(scan.points.len(), 4);
    for (k, (p, l)) in POINTS.iter().enumerate() {
        assert_eq!(scan.labels[k], *l);
        for (read, wrote) in scan.points[k].iter().zip(p) {
            assert!((read - wrote).abs() < 1e-6);
        }
    }
    assert_eq!(scan.part_labels(), vec![3, 13, 23]);
}

#[test]
fn ascii_and_binary_ply_with_every_integer_label_type_read_alike() {
    let dir = tempfile::tempdir().unwrap();
    for ty in [
        "char", "uchar", "short", "ushort", "int", "uint", "int8", "uint16", "int32",
    ] {
        let path = write(
            dir.path(),
            &format!("{ty}.ply"),
            ascii_ply(ty, "label", 4, &rows(&POINTS)).as_bytes(),
        );
        assert_points(&Scan::read(&path, None).unwrap_or_else(|e| panic!("{ty}: {e}")));
    }
    type Put = fn(i64, &mut Vec<u8>);
    let binary: [(&str, Put); 6] = [
        ("char", |l, b| b.push(l as i8 as u8)),
        ("uchar", |l, b| b.push(l as u8)),
        ("short", |l, b| b.extend((l as i16).to_le_bytes())),
        ("ushort", |l, b| b.extend((l as u16).to_le_bytes())),
        ("int", |l, b| b.extend((l as i32).to_le_bytes())),
        ("uint", |l, b| b.extend((l as u32).to_le_bytes())),
    ];
    for (ty, put) in binary {
        let path = write(dir.path(), &format!("{ty}.bin.ply"), &binary_ply(ty, put));
        assert_points(&Scan::read(&path, None).unwrap_or_else(|e| panic!("binary {ty}: {e}")));
    }
}

#[test]
fn labels_are_any_integers_and_come_from_any_usual_field_or_a_named_one() {
    let dir = tempfile::tempdir().unwrap();
    let wide = [
        ([0.0, 0.0, 0.0], 0),
        ([1.0, 0.0, 0.0], 2_147_483_648),
        ([0.0, 1.0, 0.0], 4_294_967_295),
    ];
    let path = write(
        dir.path(),
        "wide.ply",
        ascii_ply("uint", "part_id", 3, &rows(&wide)).as_bytes(),
    );
    assert_eq!(
        Scan::read(&path, None).unwrap().part_labels(),
        vec![0, 2_147_483_648, 4_294_967_295]
    );
    let negative = [([0.0, 0.0, 0.0], -5), ([1.0, 0.0, 0.0], 7)];
    for field in ["label", "part", "segment", "instance"] {
        let path = write(
            dir.path(),
            "neg.ply",
            ascii_ply("int", field, 2, &rows(&negative)).as_bytes(),
        );
        assert_eq!(
            Scan::read(&path, None).unwrap().part_labels(),
            vec![-5, 7],
            "{field}"
        );
    }
    let path = write(
        dir.path(),
        "own.ply",
        ascii_ply("int", "my_parts", 4, &rows(&POINTS)).as_bytes(),
    );
    let err = Scan::read(&path, None).unwrap_err().to_string();
    assert!(
        err.contains("own.ply") && err.contains("--label-field"),
        "{err}"
    );
    assert_points(&Scan::read(&path, Some("my_parts")).unwrap());
}

#[test]
fn text_lines_read_like_ply() {
    let dir = tempfile::tempdir().unwrap();
    let mut text = String::from("# x y z label\n\n");
    for (p, l) in POINTS {
        text.push_str(&format!("{} {}, {}\t{l}\n", p[0], p[1], p[2]));
    }
    let path = write(dir.path(), "scan.txt", text.as_bytes());
    assert_points(&Scan::read(&path, None).unwrap());
}

#[test]
fn each_bad_file_gets_one_error_naming_it_and_the_fault() {
    let dir = tempfile::tempdir().unwrap();
    let mut nan = rows(&POINTS);
    nan[2] = "0 nan 0 3 200".into();
    let one_part = [([0.0, 0.0, 0.0], 4), ([1.0, 0.0, 0.0], 4)];
    let float_label = ascii_ply("float", "label", 4, &rows(&POINTS));
    let mut truncated = binary_ply("int", |l, b| b.extend((l as i32).to_le_bytes()));
    // The third vertex's y, in the binary body: a NaN a scanner wrote.
    let mut binary_nan = truncated.clone();
    let header = binary_nan
        .windows(11)
        .position(|w| w == b"end_header\n")
        .unwrap()
        + 11;
    let at = header + 2 * 28 + 8;
    binary_nan[at..at + 8].copy_from_slice(&f64::NAN.to_le_bytes());
    truncated.truncate(truncated.len() - 10);
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("empty.ply", Vec::new(), "empty"),
        ("nan.ply", ascii_ply("int", "label", 4, &nan).into_bytes(), "Line 13"),
        ("nan.bin.ply", binary_nan, "point 2 is not finite"),
        ("short.ply", ascii_ply("int", "label", 9, &rows(&POINTS)).into_bytes(), "bad PLY body"),
        ("huge.ply", ascii_ply("int", "label", 1_000_000_000, &rows(&POINTS)).into_bytes(), "bad PLY body"),
        ("truncated.ply", truncated, "bad PLY body"),
        ("nolabel.ply", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n".to_vec(), "no per-vertex label"),
        ("float.ply", float_label.into_bytes(), "not an integer"),
        ("one.ply", ascii_ply("int", "label", 2, &rows(&one_part)).into_bytes(), "at least 2 parts"),
        ("noheader.ply", b"ply\nformat ascii 1.0\nelement vertex 1\n".to_vec(), "bad PLY header"),
        ("random.bin", (0..4096u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8).collect(), "neither a PLY"),
        ("fields.txt", b"0 0 0\n".to_vec(), "line 1: 3 fields"),
        ("label.txt", b"0 0 0 1.5\n".to_vec(), "label is not an integer"),
        ("inf.txt", b"0 0 0 1\n0 inf 0 2\n".to_vec(), "point 1 is not finite"),
    ];
    for (name, bytes, expected) in cases {
        let path = write(dir.path(), name, &bytes);
        let err = Scan::read(&path, None).unwrap_err().to_string();
        assert!(
            err.contains(name) && err.contains(expected),
            "{name}: {err}"
        );
    }
    let err = Scan::read(&dir.path().join("absent.ply"), None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("absent.ply"), "{err}");
}

#[test]
fn the_up_axis_turns_the_scan_to_z_up() {
    let scan = Scan {
        path: PathBuf::from("mem"),
        points: vec![[0.0, 1.0, 0.0], [2.0, 0.0, 0.0]],
        labels: vec![-1, 9],
    };
    let cloud = scan.part_cloud("y".parse::<Up>().unwrap());
    assert_eq!(cloud.labels, vec![0, 1]);
    assert_eq!(cloud.points[0], [0.0, 0.0, 1.0]);
    let cloud = scan.part_cloud(Up::Z);
    assert_eq!(cloud.points[1], [2.0, 0.0, 0.0]);
}
