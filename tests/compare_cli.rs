//! `platoon report A.log B.log --svg|--png`: runs side by side. The SVG parses as XML and
//! draws each run in its own colour with a legend naming the files; a PNG has the PNG
//! signature and the size of its panels; a figure of another kind, or of runs of
//! different sizes, fails before anything is written.

mod common;

use std::path::Path;

fn sim(dir: &Path, config: &str, name: &str, extra: &[&str]) -> String {
    let log = dir.join(name);
    common::sim(
        &common::config(config),
        &log,
        &[&["--duration", "10"], extra].concat(),
    );
    log.to_str().unwrap().to_string()
}

#[test]
fn two_runs_in_one_svg_and_one_png() {
    let dir = tempfile::tempdir().unwrap();
    let a = sim(dir.path(), "case3-dhmpc", "dhmpc.log", &[]);
    let b = sim(
        dir.path(),
        "case3-dh-dhsmpc",
        "b.log",
        &["--name", "stochastic"],
    );
    let svg = dir.path().join("cmp.svg");
    let (code, stdout, stderr) =
        common::platoon_output(&["report", &a, &b, "--svg", svg.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(
        stdout.matches("== ").count(),
        2,
        "a table per log: {stdout}"
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    let doc = roxmltree::Document::parse(&text).expect("the SVG is XML");
    let texts: Vec<&str> = doc.descendants().filter_map(|n| n.text()).collect();
    // A run named with --name goes by its name, another by its file.
    for label in [
        "dhmpc.log (dhmpc)",
        "stochastic (dh-dhsmpc)",
        "||e_i||_2 [m s^0.5]",
    ] {
        assert!(
            texts.iter().any(|t| t.contains(label)),
            "{label} in {texts:?}"
        );
    }
    // One colour per run: every line of run 1 in colour 1, of run 2 in colour 2.
    let strokes: Vec<&str> = doc
        .descendants()
        .filter(|n| n.has_tag_name("polyline"))
        .filter_map(|n| n.attribute("stroke"))
        .collect();
    for run in 1..=2 {
        let colour = platoon_broker::report::figure::vehicle_stroke(run);
        assert!(
            strokes.iter().filter(|&&s| s == colour).count() > 10,
            "{colour}"
        );
    }

    let png = dir.path().join("cmp.png");
    let png_arg = png.to_str().unwrap();
    let (code, _, stderr) =
        common::platoon_output(&["report", &a, &b, "--svg", png_arg, "--plot", "gaps,ttc"]);
    assert_eq!(code, 0, "{stderr}");
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let be = |at: usize| u32::from_be_bytes(bytes[at..at + 4].try_into().unwrap());
    assert_eq!(&bytes[12..16], b"IHDR");
    let compare = platoon_broker::report::compare::WIDTH;
    assert_eq!(
        (be(16), be(20)),
        (compare, platoon_broker::report::compare::height(2))
    );

    // One log, no --plot: the paper's figure, as PNG too.
    let (code, _, stderr) = common::platoon_output(&["report", &a, "--svg", png_arg]);
    assert_eq!(code, 0, "{stderr}");
    let bytes = std::fs::read(&png).unwrap();
    let be = |at: usize| u32::from_be_bytes(bytes[at..at + 4].try_into().unwrap());
    let paper = platoon_broker::report::figure::WIDTH;
    assert_eq!(
        (be(16), be(20)),
        (paper, platoon_broker::report::figure::HEIGHT)
    );
}

#[test]
fn a_figure_that_cannot_be_made_fails_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let a = sim(dir.path(), "case3-dhmpc", "a.log", &[]);
    let small = sim(
        dir.path(),
        "case3-dhmpc",
        "small.log",
        &["--set", "vehicles=5"],
    );
    let pdf = dir.path().join("x.pdf");
    // The extension is checked before the (missing) log is read.
    let (code, _, stderr) =
        common::platoon_output(&["report", "/nonexistent.log", "--svg", pdf.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("--svg") && stderr.contains(".svg or .png"),
        "{stderr}"
    );
    assert!(!pdf.exists());
    let svg = dir.path().join("x.svg");
    let (code, _, stderr) =
        common::platoon_output(&["report", &a, &small, "--svg", svg.to_str().unwrap()]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("small.log") && stderr.contains("vehicles"),
        "{stderr}"
    );
    assert!(!svg.exists());
    let csv = dir.path().join("x.csv");
    let (code, _, stderr) =
        common::platoon_output(&["report", &a, &a, "--csv", csv.to_str().unwrap()]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("--csv"), "{stderr}");
}
