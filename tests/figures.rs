//! The figures as SVG text: each test runs the CLI, parses the elements the figure emits (no
//! SVG library: opening tags and their attributes) and asserts the parts a reader needs — the
//! legend outside the plot area with a sample per entry, nice tick values, labels, markers.

use std::path::PathBuf;
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("safeswitch-figures-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run(args: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_safeswitch"))
        .args(args)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success(),
        "{args:?}\n{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

/// The opening tags `<name …>` (attribute text included), in document order.
fn tags<'a>(svg: &'a str, name: &str) -> Vec<&'a str> {
    let open = format!("<{name}");
    svg.match_indices(&open)
        .filter(|(i, _)| {
            svg[i + open.len()..]
                .chars()
                .next()
                .is_some_and(|c| c == ' ' || c == '>' || c == '/')
        })
        .map(|(i, _)| &svg[i..i + svg[i..].find('>').unwrap() + 1])
        .collect()
}

fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let i = tag.find(&key)? + key.len();
    Some(&tag[i..i + tag[i..].find('"')?])
}

fn num(tag: &str, name: &str) -> f64 {
    attr(tag, name)
        .unwrap_or_else(|| panic!("no {name} in {tag}"))
        .parse()
        .unwrap()
}

/// The text content of `<text …>…</text>` elements whose tag contains `marker`, tags stripped.
fn texts(svg: &str, marker: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find("<text") {
        let tail = &rest[i..];
        let end = tail.find("</text>").unwrap();
        let tag_end = tail.find('>').unwrap();
        let tag = &tail[..=tag_end];
        if tag.contains(marker) {
            let mut body = String::new();
            let mut inside = false;
            for c in tail[tag_end + 1..end].chars() {
                match c {
                    '<' => inside = true,
                    '>' => inside = false,
                    c if !inside => body.push(c),
                    _ => {}
                }
            }
            out.push((tag.to_string(), body));
        }
        rest = &tail[end..];
    }
    out
}

/// (x, right edge) of the plot area.
fn plot_area(svg: &str) -> (f64, f64) {
    let r = tags(svg, "rect")
        .into_iter()
        .find(|t| t.contains(r#"id="plot-area""#))
        .expect("a plot-area rect");
    (num(r, "x"), num(r, "x") + num(r, "width"))
}

/// The legend group's text and its translate(x, y).
fn legend(svg: &str) -> (&str, f64, f64) {
    let i = svg.find(r#"<g id="legend""#).expect("a legend group");
    let tag = &svg[i..i + svg[i..].find('>').unwrap()];
    let t = attr(tag, "transform").unwrap();
    let inner = t.trim_start_matches("translate(").trim_end_matches(')');
    let (x, y) = inner.split_once(',').unwrap();
    let body_end = i + svg[i..].find("\n</g>").unwrap();
    (&svg[i..body_end], x.parse().unwrap(), y.parse().unwrap())
}

/// Each legend entry: (sample markup, label text). Fails if an entry has no sample element.
fn legend_entries(svg: &str) -> Vec<(String, String)> {
    let (body, x, _) = legend(svg);
    let (_, right) = plot_area(svg);
    assert!(
        x >= right,
        "legend at x = {x} inside the plot area (right edge {right})"
    );
    let entries: Vec<(String, String)> = body
        .split(r#"<g class="entry""#)
        .skip(1)
        .map(|e| {
            let text_at = e.find("<text").expect("entry without a label");
            let sample = &e[..text_at];
            assert!(
                ["<line", "<rect", "<circle", "<path"]
                    .iter()
                    .any(|s| sample.contains(s)),
                "legend entry without a sample element: {e}"
            );
            let label = texts(&e[text_at..], "")[0].1.clone();
            (sample.to_string(), label)
        })
        .collect();
    assert!(!entries.is_empty(), "empty legend");
    entries
}

/// True if `step` is 1, 2 or 5 × 10^k.
fn nice_step(step: f64) -> bool {
    let k = step.log10().floor();
    let m = step / 10f64.powf(k);
    [1.0, 2.0, 5.0, 10.0].iter().any(|n| (m - n).abs() < 1e-6)
}

/// Tick labels of one axis (by text-anchor) are evenly spaced nice numbers, at least 3.
fn assert_nice_ticks(svg: &str, anchor: &str) {
    let values: Vec<f64> = texts(svg, r#"class="tick""#)
        .into_iter()
        .filter(|(tag, _)| tag.contains(&format!(r#"text-anchor="{anchor}""#)))
        .map(|(_, v)| v.parse().unwrap_or_else(|_| panic!("tick label {v:?}")))
        .collect();
    assert!(values.len() >= 3, "{anchor} ticks: {values:?}");
    let step = values[1] - values[0];
    assert!(nice_step(step), "tick step {step} of {values:?}");
    for (i, v) in values.iter().enumerate() {
        assert!(
            (v / step - (v / step).round()).abs() < 1e-6,
            "{v} off the grid"
        );
        assert!((v - values[0] - i as f64 * step).abs() < 1e-6 * step.max(1.0));
    }
}

/// The Fig.-4 figure's parts, on any certificate.
fn assert_basins_figure(svg: &str, prims: usize) {
    let entries = legend_entries(svg);
    let labels: Vec<&str> = entries.iter().map(|(_, l)| l.as_str()).collect();
    let count = |p: &str| labels.iter().filter(|l| l.starts_with(p)).count();
    assert_eq!(count("basin B of"), prims, "{labels:?}");
    assert_eq!(count("fixed point of"), prims, "{labels:?}");
    assert_eq!(count("certified reach M(μ^N̄0 ω)"), prims, "{labels:?}");
    assert_eq!(count("start set ∩p Mp(ω)"), 1, "{labels:?}");
    assert_eq!(count("left ∩p int Bp"), 1, "{labels:?}");
    // the reach samples are distinguishable: one fill colour per primitive
    let mut fills: Vec<&str> = entries
        .iter()
        .filter(|(_, l)| l.starts_with("certified reach"))
        .map(|(s, _)| attr(s, "fill").unwrap())
        .collect();
    fills.sort();
    fills.dedup();
    assert_eq!(fills.len(), prims, "reach fills {fills:?}");
    assert_nice_ticks(svg, "middle");
    assert_nice_ticks(svg, "end");
    // the y-label is left of every y tick label's right end minus its width (no overlap): the
    // rotated label's x plus half the font size stays left of the widest tick label's start
    let ylabel = texts(svg, "rotate(-90")
        .into_iter()
        .next()
        .expect("a rotated y-label");
    let lx = num(&ylabel.0, "x");
    for (tag, v) in texts(svg, r#"text-anchor="end""#)
        .into_iter()
        .filter(|(t, _)| t.contains(r#"class="tick""#))
    {
        let start = num(&tag, "x") - 8.0 * v.chars().count() as f64;
        assert!(
            lx + 8.0 < start,
            "y-label at {lx} collides with tick {v} at {start}"
        );
    }
}

#[test]
fn basins_figure_of_the_demo() {
    let dir = scratch("demo");
    let f = dir.join("fig.svg");
    run(&[
        "simulate",
        "--cert",
        "certificates/demo-three-gaits.json",
        "--runs",
        "200",
        "--disturbance",
        "0.123456",
        "--svg",
        f.to_str().unwrap(),
    ]);
    let svg = std::fs::read_to_string(&f).unwrap();
    assert_basins_figure(&svg, 3);
    let title = &texts(&svg, r#"font-size="15""#)[0].1;
    assert!(
        !title.contains('/') && !title.contains(".json"),
        "title is a path: {title}"
    );
    assert!(
        title.contains("F = 0.123") && !title.contains("0.1234"),
        "{title}"
    );
    // one polyline per run shown, joining its points in order
    let shown: usize = title
        .split(" runs shown")
        .next()
        .unwrap()
        .rsplit(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let lines = tags(&svg, "polyline");
    assert_eq!(lines.len(), shown, "{title}");
    let points: usize = lines
        .iter()
        .map(|l| attr(l, "points").unwrap().split(' ').count())
        .sum();
    assert_eq!(points, tags(&svg, "circle").len() - 3);
    // no escapes inside the certificate; the legend says 0
    let plot = &svg[..svg.find(r#"<g id="legend""#).unwrap()];
    assert!(!plot.contains(r#"<g class="escape">"#));
    assert!(legend(&svg).0.contains("left ∩p int Bp (0 points)"));
}

#[test]
fn basins_figure_marks_escapes_above_everything() {
    let dir = scratch("escapes");
    let f = dir.join("fig.svg");
    run(&[
        "simulate",
        "--cert",
        "certificates/demo-three-gaits.json",
        "--runs",
        "200",
        "--disturbance",
        "1000",
        "--disturbance-kind",
        "adversarial",
        "--svg",
        f.to_str().unwrap(),
    ]);
    let svg = std::fs::read_to_string(&f).unwrap();
    assert_basins_figure(&svg, 3);
    let (legend_body, ..) = legend(&svg);
    let plot = &svg[..svg.find(r#"<g id="legend""#).unwrap()];
    let escapes = plot.matches(r#"<g class="escape">"#).count();
    assert!(escapes > 0, "no escape marked");
    assert!(legend_body.contains(&format!("left ∩p int Bp ({escapes} points)")));
    // red crosses, after every trajectory point and basin
    let first = plot.find(r#"<g class="escape">"#).unwrap();
    assert!(plot[first..].contains("#ff0000"));
    assert!(!plot[first..].contains("<circle") && !plot[first..].contains("<polyline"));
}

/// The leader's figures of one scenario: (stdout, path, signal, basins).
fn leader(kind: &str) -> (String, String, String, String) {
    let dir = scratch(kind);
    let out = run(&[
        "simulate",
        "--cert",
        "certificates/biped3d.json",
        "--pubkey",
        "certificates/biped3d.pub",
        "--leader",
        kind,
        "--figures",
        dir.to_str().unwrap(),
    ]);
    let read =
        |f: &str| std::fs::read_to_string(dir.join(format!("leader-{kind}-{f}.svg"))).unwrap();
    (out, read("path"), read("signal"), read("basins"))
}

fn strides(out: &str) -> usize {
    let l = out.lines().find(|l| l.starts_with("leader:")).unwrap();
    l.split(", ")
        .find_map(|p| p.strip_suffix(" strides"))
        .unwrap()
        .parse()
        .unwrap()
}

fn assert_top_view(svg: &str, n: usize) {
    let axis = texts(svg, "");
    assert!(axis.iter().any(|(_, t)| t == "x [m]"), "no x label");
    assert!(axis.iter().any(|(_, t)| t == "y [m]"), "no y label");
    let entries = legend_entries(svg);
    let mut styles = Vec::new();
    for name in ["G1 alone", "paper's rule", "certified supervisor"] {
        let (sample, _) = entries
            .iter()
            .find(|(_, l)| l == name)
            .unwrap_or_else(|| panic!("no legend entry {name}"));
        styles.push(
            attr(sample, "stroke-dasharray")
                .unwrap_or("solid")
                .to_string(),
        );
    }
    let mut distinct = styles.clone();
    distinct.sort();
    distinct.dedup();
    assert_eq!(distinct.len(), 3, "strategy line styles {styles:?}");
    // the strategies' polylines carry the legend's styles
    let lines: Vec<String> = tags(svg, "polyline")
        .iter()
        .map(|t| attr(t, "stroke-dasharray").unwrap_or("solid").to_string())
        .collect();
    assert_eq!(lines, styles);
    for l in [
        "leader's path",
        "leader at each stride start",
        "stance foot (one per step)",
    ] {
        assert!(entries.iter().any(|(_, e)| e == l), "no legend entry {l}");
    }
    assert_eq!(
        svg.matches(r#"class="leader-stride""#).count(),
        n,
        "one leader dot per stride"
    );
}

#[test]
fn leader_curve_figures() {
    let (out, path, signal, basins) = leader("curve");
    let n = strides(&out);
    assert_top_view(&path, n);
    // a fall of G1 alone on the curve is drawn as a labelled cross (the event-controlled G1
    // does not fall on the R = 8 m curve; it ends far off the path, which the top view shows)
    if out.contains("FELL at stride") {
        let k: usize = out
            .split("FELL at stride ")
            .nth(1)
            .unwrap()
            .split(':')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        let i = path.find(r#"<g class="fall">"#).expect("no fall marker");
        let fall = &path[i..i + path[i..].find("</g>").unwrap()];
        assert!(fall.contains("<path") && fall.contains(&format!("G1 alone falls (stride {k})")));
        assert!(
            legend_entries(&path)
                .iter()
                .any(|(_, l)| l.starts_with("fall"))
        );
    } else {
        assert!(
            !path.contains(r#"class="fall""#),
            "a fall marker without a fall"
        );
    }
    assert_signals(&out, &signal, n);
    assert_basins_figure(&basins, 3);
}

#[test]
fn leader_straight_figures() {
    let (out, path, signal, basins) = leader("straight");
    let n = strides(&out);
    assert_top_view(&path, n);
    assert!(
        !path.contains(r#"class="fall""#),
        "nobody falls on the straight"
    );
    assert_signals(&out, &signal, n);
    assert_basins_figure(&basins, 3);
}

/// The paper's rule above the certified supervisor, each labelled, each a step trace with the
/// switch count the run printed.
fn assert_signals(out: &str, svg: &str, n: usize) {
    let labels = texts(svg, r#"class="panel-label""#);
    assert_eq!(labels.len(), 2, "{labels:?}");
    assert!(labels[0].1.starts_with("paper's rule"), "{labels:?}");
    assert!(
        labels[1].1.starts_with("certified supervisor"),
        "{labels:?}"
    );
    assert!(
        num(&labels[0].0, "y") < num(&labels[1].0, "y"),
        "the rule is above"
    );
    let printed: Vec<usize> = out
        .lines()
        .filter_map(|l| l.trim().strip_prefix("σ = "))
        .map(|l| {
            l.split(": ")
                .nth(1)
                .unwrap()
                .split(' ')
                .next()
                .unwrap()
                .parse()
                .unwrap()
        })
        .collect();
    assert_eq!(printed.len(), 2, "{out}");
    let traces = tags(svg, "polyline");
    assert_eq!(traces.len(), 2);
    for (t, (label, want)) in traces.iter().zip(labels.iter().zip(&printed)) {
        let ys: Vec<&str> = attr(t, "points")
            .unwrap()
            .split(' ')
            .map(|p| p.split(',').nth(1).unwrap())
            .collect();
        assert_eq!(ys.len(), 2 * n);
        let changes = ys.windows(2).filter(|w| w[0] != w[1]).count();
        assert_eq!(changes, *want, "{}", label.1);
        assert!(label.1.contains(&format!("{want} switches")), "{}", label.1);
    }
}
