//! Bad input gives exit code 2 and a message naming the file and the line
//! (text) or byte offset (binary) and what was expected; never a panic.

mod common;

use std::path::{Path, PathBuf};

use common::{fenestra, fixture, path_str, stderr, two_setup_scan};
use fenestra::io::{self, Format};

fn written(dir: &Path, name: &str, format: Format) -> PathBuf {
    let path = dir.join(name);
    io::write_scan(&path, Some(format), &two_setup_scan()).unwrap();
    path
}

/// Runs `fenestra info` on `path`, expects exit 2, returns stderr.
fn rejected(path: &Path) -> String {
    let out = fenestra(&["info", path_str(path)]);
    let err = stderr(&out);
    assert_eq!(
        out.status.code(),
        Some(2),
        "exit code for {}: {err}",
        path.display()
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains(path_str(path)), "names the file: {err}");
    err
}

fn truncate(path: &Path, keep: usize) {
    let bytes = std::fs::read(path).unwrap();
    std::fs::write(path, &bytes[..keep]).unwrap();
}

#[test]
fn truncated_ptx_names_the_line_and_the_missing_points() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cut.ptx");
    let text = std::fs::read_to_string(fixture("scans/two_blocks.ptx")).unwrap();
    let cut: Vec<&str> = text.lines().take(14).collect();
    std::fs::write(&path, cut.join("\n") + "\n").unwrap();
    let err = rejected(&path);
    assert!(
        err.contains("line 15") && err.contains("2 points of PTX block 0 still to come"),
        "{err}"
    );
}

#[test]
fn ptx_point_with_text_where_a_number_belongs_names_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.ptx");
    let text = std::fs::read_to_string(fixture("scans/two_blocks.ptx")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    // The second point of the first block (its header is ten lines).
    lines[11] = "1.0 2.0 oops 0.5 1 2 3".into();
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    let err = rejected(&path);
    assert!(
        err.contains("line 12") && err.contains("PTX point") && err.contains("\"oops\""),
        "{err}"
    );
}

#[test]
fn ptx_header_with_text_where_a_count_belongs() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.ptx");
    std::fs::write(&path, "2\nthree\n").unwrap();
    let err = rejected(&path);
    assert!(
        err.contains("line 2") && err.contains("rows") && err.contains("\"three\""),
        "{err}"
    );
}

#[test]
fn binary_ply_promising_more_vertices_than_it_holds() {
    let dir = tempfile::tempdir().unwrap();
    let path = written(dir.path(), "short.ply", Format::Ply);
    let len = std::fs::metadata(&path).unwrap().len() as usize;
    truncate(&path, len - 10);
    let err = rejected(&path);
    assert!(
        err.contains("byte ") && err.contains("file ends") && err.contains("vertices"),
        "{err}"
    );
}

#[test]
fn non_numeric_field_names_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.xyz");
    std::fs::write(&path, "1 2 3\n4 5 6\n7 eight 9\n").unwrap();
    let err = rejected(&path);
    assert!(
        err.contains("line 3") && err.contains("expected a number") && err.contains("eight"),
        "{err}"
    );
}

#[test]
fn ply_coordinates_of_the_wrong_type_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("uchar.ply");
    std::fs::write(
        &path,
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty uchar x\nproperty float y\nproperty float z\nend_header\n1 2 3\n",
    )
    .unwrap();
    let err = rejected(&path);
    assert!(
        err.contains("line 3") && err.contains("must be float or double"),
        "{err}"
    );

    let path = dir.path().join("typo.ply");
    std::fs::write(
        &path,
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty flot x\nend_header\n",
    )
    .unwrap();
    let err = rejected(&path);
    assert!(
        err.contains("line 4") && err.contains("unknown PLY property type \"flot\""),
        "{err}"
    );
}

#[test]
fn a_ply_header_that_does_not_give_points_says_what_it_lacks() {
    let dir = tempfile::tempdir().unwrap();
    let head = "ply\nformat ascii 1.0\n";
    let xyz = "property float x\nproperty float y\nproperty float z\n";
    let cases = [
        (
            format!("{head}element face 1\nproperty list uchar int vertex_indices\nend_header\n"),
            "line 5",
            "PLY header has no vertex element",
        ),
        (
            format!(
                "{head}element vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n"
            ),
            "line 3",
            "vertex has no property z",
        ),
        (
            format!(
                "{head}element vertex 1\nproperty list uchar float x\nproperty float y\nproperty float z\nend_header\n"
            ),
            "line 3",
            "vertex property x is a list",
        ),
        (
            format!(
                "{head}element camera 2\nproperty float k\nelement vertex 1\n{xyz}end_header\n0.5\n"
            ),
            "line 11",
            "file ends inside element camera",
        ),
        (
            format!(
                "ply\nformat binary_little_endian 1.0\nelement face 1\nproperty list uchar int vertex_indices\nelement vertex 1\n{xyz}end_header\n"
            ),
            "",
            "element face before vertex has list properties",
        ),
    ];
    for (k, (text, line, message)) in cases.iter().enumerate() {
        let path = dir.path().join(format!("header{k}.ply"));
        std::fs::write(&path, text).unwrap();
        let err = rejected(&path);
        assert!(err.contains(line) && err.contains(message), "{err}");
    }
}

#[test]
fn a_pcd_without_a_coordinate_or_whose_sizes_disagree_says_where() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("xy.pcd");
    std::fs::write(
        &path,
        "VERSION .7\nFIELDS x y\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nWIDTH 1\nHEIGHT 1\n\
         VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1\nDATA ascii\n1 2\n",
    )
    .unwrap();
    let err = rejected(&path);
    assert!(
        err.contains("line 10") && err.contains("PCD has no field z"),
        "{err}"
    );

    // The binary_compressed sizes: compressed, then uncompressed, after DATA.
    let path = written(dir.path(), "sizes.pcd", Format::PcdCompressed);
    let good = std::fs::read(&path).unwrap();
    let data = good
        .windows(22)
        .position(|w| w == b"DATA binary_compressed")
        .unwrap()
        + 23;
    let with = |at: usize, value: u32| {
        let mut bytes = good.clone();
        bytes[at..at + 4].copy_from_slice(&value.to_le_bytes());
        std::fs::write(&path, &bytes).unwrap();
        rejected(&path)
    };
    let err = with(data + 4, 12);
    assert!(
        err.contains(&format!("byte {}", data + 4)) && err.contains("uncompressed size 12 differs"),
        "{err}"
    );
    let err = with(data, 1);
    assert!(
        err.contains(&format!("byte {data}")) && err.contains("compressed size 1 cannot hold"),
        "{err}"
    );
}

#[test]
fn corrupt_lzf_block_names_its_offset() {
    let dir = tempfile::tempdir().unwrap();
    let path = written(dir.path(), "bad.pcd", Format::PcdCompressed);
    let mut bytes = std::fs::read(&path).unwrap();
    let data = bytes
        .windows(22)
        .position(|w| w == b"DATA binary_compressed")
        .unwrap()
        + 23;
    // A back-reference before any output exists: corrupt in every decoder.
    bytes[data + 8] = 0xe0;
    std::fs::write(&path, &bytes).unwrap();
    let err = rejected(&path);
    assert!(
        err.contains(&format!("byte {}", data + 8)) && err.contains("corrupt LZF block"),
        "{err}"
    );
}

#[test]
fn pcd_whose_point_count_disagrees_with_its_grid() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("grid.pcd");
    std::fs::write(
        &path,
        "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 2\nPOINTS 5\nDATA ascii\n",
    )
    .unwrap();
    let err = rejected(&path);
    assert!(
        err.contains("line 9") && err.contains("POINTS 5 differs from WIDTH × HEIGHT = 6"),
        "{err}"
    );
}

#[test]
fn e57_with_a_bad_page_checksum_names_the_page_offset() {
    let dir = tempfile::tempdir().unwrap();
    let path = written(dir.path(), "bad.e57", Format::E57);
    let mut bytes = std::fs::read(&path).unwrap();
    bytes[1024 + 100] ^= 0x55;
    std::fs::write(&path, &bytes).unwrap();
    let err = rejected(&path);
    assert!(
        err.contains("byte 1024") && err.contains("checksum"),
        "{err}"
    );
}

#[test]
fn truncated_las_names_the_byte_where_points_stop() {
    let dir = tempfile::tempdir().unwrap();
    let path = written(dir.path(), "cut.las", Format::Las);
    let len = std::fs::metadata(&path).unwrap().len() as usize;
    truncate(&path, len - 100);
    let err = rejected(&path);
    assert!(
        err.contains("byte ") && err.contains("120 the header announces"),
        "{err}"
    );
}

#[test]
fn non_finite_coordinates_are_skipped_counted_and_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nan.xyz");
    std::fs::write(&path, "1 2 3\nnan 2 3\n4 inf 6\n7 8 9\n").unwrap();
    let out = fenestra(&["info", "--json", path_str(&path)]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(info["points"], 2);
    assert_eq!(info["skipped"]["non_finite"], 2);

    let out = fenestra(&[
        "convert",
        path_str(&path),
        path_str(&dir.path().join("out.ply")),
    ]);
    assert_eq!(out.status.code(), Some(0));
    assert!(
        stderr(&out).contains("skipped 2 points with non-finite coordinates"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn unknown_extension_and_missing_file_and_bad_usage_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scan.dat");
    std::fs::write(&path, "1 2 3\n").unwrap();
    assert!(rejected(&path).contains("--format"));
    let out = fenestra(&["info", "--format", "xyz", path_str(&path)]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "--format overrides the extension"
    );

    rejected(&dir.path().join("absent.ptx"));
    assert_eq!(fenestra(&["info"]).status.code(), Some(2));
    assert_eq!(
        fenestra(&["convert", "--to", "nonsense", "a", "b"])
            .status
            .code(),
        Some(2)
    );
}

#[test]
fn a_bad_file_does_not_stop_info_on_the_others() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.xyz");
    std::fs::write(&bad, "1 2 x\n").unwrap();
    let good = fixture("scans/two_blocks.ptx");
    let out = fenestra(&["info", "--json", path_str(&bad), path_str(&good)]);
    assert_eq!(out.status.code(), Some(2));
    let line: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(line["points"], 8);
}

#[test]
fn garbage_in_every_reader_is_an_error_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let mut state = 7u32;
    let garbage: Vec<u8> = (0..5000)
        .map(|_| {
            state = state.wrapping_mul(1_103_515_245).wrapping_add(12345);
            (state >> 16) as u8
        })
        .collect();
    for ext in ["ptx", "pts", "xyz", "ply", "pcd", "las", "e57"] {
        let path = dir.path().join(format!("garbage.{ext}"));
        std::fs::write(&path, &garbage).unwrap();
        rejected(&path);
    }
}

/// Found by the PCD fuzz target: a header line holding only a comma.
#[test]
fn pcd_header_line_of_separators_only_is_an_error_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("comma.pcd");
    std::fs::write(&path, "# .PCD v7\n,\n").unwrap();
    let err = rejected(&path);
    assert!(err.contains("file ends before the DATA line"), "{err}");
}

/// A header may promise enormous records; reading stays within bounded
/// chunks and ends in an error naming where the file ran out.
#[test]
fn very_wide_records_do_not_allocate_beyond_the_chunk_size() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("wide.pcd");
    std::fs::write(
        &path,
        "VERSION 0.7\nFIELDS x y z pad\nSIZE 4 4 4 8\nTYPE F F F F\nCOUNT 1 1 1 65536\nWIDTH 100000\nHEIGHT 1\nPOINTS 100000\nDATA binary\n0123",
    )
    .unwrap();
    let err = rejected(&path);
    assert!(err.contains("file ends") && err.contains("byte "), "{err}");
}
