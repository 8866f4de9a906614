//! Exported scaffold clouds open in the tools inspectors use: laspy reads sitescan's LAS and
//! plyfile its PLY (binary and ASCII), every coordinate within the LAS scale.

use crate::common;

use serde_json::Value;
use sitescan_core::io::{LasOptions, PlyFormat, write_las, write_ply};
use sitescan_core::types::{PointCloud, Time};

/// A scaffold-like cloud far from the origin (map frames of real sites are), with negative
/// coordinates, a spread of intensities and a few exact-binary values.
fn known_cloud() -> PointCloud {
    let mut cloud = PointCloud::new(Time::from_ns(1_700_000_000_000_000_000), "map");
    for i in 0..500 {
        let t = i as f32;
        cloud.positions_m.push([
            4_500.0 + 0.37 * t,
            -1_250.0 + (t * 0.1).sin() * 3.0,
            -0.5 + 0.021 * t,
        ]);
        cloud.intensity.push((i % 97) as f32 * 2.5);
    }
    cloud.positions_m.push([4_500.0, -1_253.0, -0.5]);
    cloud.intensity.push(0.0);
    cloud
}

fn floats(v: &Value, key: &str) -> Vec<f64> {
    v[key]
        .as_array()
        .unwrap_or_else(|| panic!("peer output has no `{key}`: {v}"))
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

#[test]
fn laspy_and_plyfile_read_what_sitescan_exports() {
    let Some(python) = common::peer_python_or_skip("export_peers") else {
        return;
    };
    let dir = common::scratch_dir("export_peers");
    let cloud = known_cloud();
    let (las, ply_bin, ply_ascii) = (
        dir.join("scaffold.las"),
        dir.join("scaffold_bin.ply"),
        dir.join("scaffold_ascii.ply"),
    );
    let q = write_las(
        std::fs::File::create(&las).expect("create las"),
        &cloud,
        &LasOptions::default(),
    )
    .expect("write las");
    for (path, format) in [
        (&ply_bin, PlyFormat::BinaryLittleEndian),
        (&ply_ascii, PlyFormat::Ascii),
    ] {
        write_ply(
            std::fs::File::create(path).expect("create ply"),
            &cloud,
            format,
        )
        .expect("write ply");
    }

    let out = std::process::Command::new(python)
        .arg(common::repo_root().join("tests/peers/read_export.py"))
        .args([&las, &ply_bin, &ply_ascii])
        .output()
        .expect("run read_export.py");
    assert!(
        out.status.success(),
        "read_export.py failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let read: Value = serde_json::from_slice(&out.stdout).expect("peer JSON");
    let key = |p: &std::path::Path| p.display().to_string();

    // LAS: the header as laspy sees it, and every point within half the scale.
    let l = &read[key(&las)];
    assert_eq!(l["version"], "1.2");
    assert_eq!(l["point_format"], 0);
    assert_eq!(l["point_count"], cloud.len());
    assert_eq!(l["offset_to_point_data"], 227);
    assert_eq!(floats(l, "scales"), q.scale_m.to_vec());
    assert_eq!(floats(l, "offsets"), q.offset_m.to_vec());
    assert_eq!(floats(l, "offsets"), vec![4_500.0, -1_253.0, -1.0]);
    assert_eq!(l["return_number"], serde_json::json!([1]));
    assert_eq!(l["number_of_returns"], serde_json::json!([1]));
    let max_intensity = cloud.intensity.iter().copied().fold(0.0f32, f32::max);
    for (axis, name) in ["x", "y", "z"].iter().enumerate() {
        let got = floats(l, name);
        assert_eq!(got.len(), cloud.len());
        let want: Vec<f64> = cloud
            .positions_m
            .iter()
            .map(|p| f64::from(p[axis]))
            .collect();
        for (i, (g, w)) in got.iter().zip(&want).enumerate() {
            assert!(
                (g - w).abs() <= 0.5 * q.scale_m[axis] + 1e-9,
                "LAS {name}[{i}]: laspy read {g}, sitescan had {w}"
            );
        }
        let (lo, hi) = want
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(*v), b.max(*v)));
        assert!(
            (floats(l, "mins")[axis] - lo).abs() <= q.scale_m[axis],
            "LAS min {name}"
        );
        assert!(
            (floats(l, "maxs")[axis] - hi).abs() <= q.scale_m[axis],
            "LAS max {name}"
        );
    }
    let intensity = floats(l, "intensity");
    for (i, (g, w)) in intensity.iter().zip(&cloud.intensity).enumerate() {
        let want = (w * 65535.0 / max_intensity).round() as f64;
        assert_eq!(*g, want, "LAS intensity[{i}]");
    }

    // PLY, both encodings: exactly the f32 values written (compared as f32: serde_json's default
    // float parsing may miss the last bit of an f64).
    for (path, format) in [(&ply_bin, "binary_little_endian"), (&ply_ascii, "ascii")] {
        let p = &read[key(path)];
        assert_eq!(p["format"], format!("format {format} 1.0"));
        assert_eq!(
            p["properties"],
            serde_json::json!(["x", "y", "z", "intensity"])
        );
        assert!(
            p["comments"]
                .as_array()
                .is_some_and(|c| c.iter().any(|c| c == "frame_id map")),
            "{format}: frame comment: {}",
            p["comments"]
        );
        for (axis, name) in ["x", "y", "z"].iter().enumerate() {
            let got = floats(p, name);
            assert_eq!(got.len(), cloud.len());
            for (i, (g, pt)) in got.iter().zip(&cloud.positions_m).enumerate() {
                assert_eq!(*g as f32, pt[axis], "PLY {format} {name}[{i}]");
            }
        }
        let got: Vec<f32> = floats(p, "intensity").iter().map(|v| *v as f32).collect();
        assert_eq!(got, cloud.intensity, "PLY {format} intensity");
    }
}
