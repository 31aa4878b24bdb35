//! Reading the SVG figures back: their texts, their legends, and whether every text fits
//! its canvas (glyph widths estimated from the font size).

#![allow(dead_code)]

/// Width of a glyph as a fraction of the font size: 0.6 em is wider than the average
/// sans-serif glyph (digits and capitals are about 0.55–0.6 em, lower case about 0.5), so
/// an estimate that fits is a text that fits.
pub const GLYPH_EM: f64 = 0.6;

/// Every `<text>` content of the SVG, after checking it parses as XML with an `svg` root.
pub fn texts(svg: &str) -> Vec<String> {
    let doc = roxmltree::Document::parse(svg).expect("SVG parses as XML");
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    doc.descendants()
        .filter(|n| n.has_tag_name("text"))
        .filter_map(|n| n.text())
        .map(|s| s.trim().to_string())
        .collect()
}

/// The texts of a file.
pub fn file_texts(p: &std::path::Path) -> Vec<String> {
    texts(&std::fs::read_to_string(p).unwrap())
}

/// The entries of each legend (`<g class="legend">`): its texts that are not its bold
/// title line, checked against the group's `data-entries`.
pub fn legends(svg: &str) -> Vec<Vec<String>> {
    let doc = roxmltree::Document::parse(svg).expect("SVG parses as XML");
    doc.descendants()
        .filter(|n| n.has_tag_name("g") && n.attribute("class") == Some("legend"))
        .map(|g| {
            let e: Vec<String> = g
                .children()
                .filter(|n| n.has_tag_name("text") && n.attribute("font-weight") != Some("bold"))
                .filter_map(|n| n.text())
                .map(|s| s.trim().to_string())
                .collect();
            let said: usize = g.attribute("data-entries").unwrap().parse().unwrap();
            assert_eq!(said, e.len(), "data-entries against the drawn entries");
            e
        })
        .collect()
}

/// Every legend entry of a file.
pub fn legend_entries(p: &std::path::Path) -> Vec<String> {
    legends(&std::fs::read_to_string(p).unwrap())
        .into_iter()
        .flatten()
        .collect()
}

fn px(s: &str) -> f64 {
    s.trim_end_matches("px").parse().unwrap_or(0.0)
}

/// The estimated box of every non-empty text, `(text, x0, y0, x1, y1)` in canvas pixels:
/// width `GLYPH_EM · size · chars`, height from 0.8 em above to 0.2 em below the baseline,
/// placed by `text-anchor` and `dy` (`0.76em` top, `0.5ex` centre, `-0.5ex` bottom
/// anchors, as plotters writes them), rotated by a `rotate(a, cx, cy)` transform.
pub fn text_boxes(svg: &str) -> Vec<(String, f64, f64, f64, f64)> {
    let doc = roxmltree::Document::parse(svg).expect("SVG parses as XML");
    let mut v = Vec::new();
    for n in doc.descendants().filter(|n| n.has_tag_name("text")) {
        let t = n.text().unwrap_or("").trim();
        if t.is_empty() {
            continue;
        }
        let fs = px(n.attribute("font-size").unwrap_or("16"));
        let (x, y) = (
            px(n.attribute("x").unwrap_or("0")),
            px(n.attribute("y").unwrap_or("0")),
        );
        let w = GLYPH_EM * fs * t.chars().count() as f64;
        let dy = match n.attribute("dy").unwrap_or("0") {
            d if d.ends_with("em") => d.trim_end_matches("em").parse::<f64>().unwrap() * fs,
            d if d.ends_with("ex") => d.trim_end_matches("ex").parse::<f64>().unwrap() * fs * 0.5,
            d => px(d),
        };
        let base = y + dy;
        let (x0, x1) = match n.attribute("text-anchor").unwrap_or("start") {
            "middle" => (x - w / 2.0, x + w / 2.0),
            "end" => (x - w, x),
            _ => (x, x + w),
        };
        let (y0, y1) = (base - 0.8 * fs, base + 0.2 * fs);
        let corners = [(x0, y0), (x1, y0), (x0, y1), (x1, y1)];
        let rotated: Vec<(f64, f64)> = match n.attribute("transform") {
            Some(tr) if tr.starts_with("rotate(") => {
                let a: Vec<f64> = tr
                    .trim_start_matches("rotate(")
                    .trim_end_matches(')')
                    .split(',')
                    .map(|s| s.trim().parse().unwrap())
                    .collect();
                let (th, cx, cy) = (a[0].to_radians(), a[1], a[2]);
                corners
                    .iter()
                    .map(|&(px, py)| {
                        let (dx, dy) = (px - cx, py - cy);
                        (
                            cx + dx * th.cos() - dy * th.sin(),
                            cy + dx * th.sin() + dy * th.cos(),
                        )
                    })
                    .collect()
            }
            _ => corners.to_vec(),
        };
        let xs = rotated.iter().map(|p| p.0);
        let ys = rotated.iter().map(|p| p.1);
        v.push((
            t.to_string(),
            xs.clone().fold(f64::INFINITY, f64::min),
            ys.clone().fold(f64::INFINITY, f64::min),
            xs.fold(f64::NEG_INFINITY, f64::max),
            ys.fold(f64::NEG_INFINITY, f64::max),
        ));
    }
    v
}

/// The texts that leave the canvas (`width` × `height` of the `svg` element).
pub fn clipped(svg: &str) -> Vec<String> {
    let doc = roxmltree::Document::parse(svg).expect("SVG parses as XML");
    let root = doc.root_element();
    let (w, h) = (
        px(root.attribute("width").unwrap()),
        px(root.attribute("height").unwrap()),
    );
    text_boxes(svg)
        .into_iter()
        .filter(|b| b.1 < 0.0 || b.2 < 0.0 || b.3 > w || b.4 > h)
        .map(|b| {
            format!(
                "'{}' at [{:.0}, {:.0}]–[{:.0}, {:.0}] on {w}×{h}",
                b.0, b.1, b.2, b.3, b.4
            )
        })
        .collect()
}
