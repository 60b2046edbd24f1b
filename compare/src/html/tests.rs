use super::*;
use crate::check::{compare, Comparison, Run};
use crate::synthetic::{as_code, base, scale_all_stresses};

fn comparison(label: &str) -> Comparison {
    let mut y = as_code("yade");
    scale_all_stresses(&mut y, 1.01);
    compare(
        Run {
            label: "crossdem".into(),
            result: base(),
        },
        vec![
            Run {
                label: "lammps".into(),
                result: as_code("lammps"),
            },
            Run {
                label: label.into(),
                result: y,
            },
        ],
    )
}

#[test]
fn escape_covers_markup_and_quotes() {
    assert_eq!(
        escape("<a href=\"x\">&'</a>"),
        "&lt;a href=&quot;x&quot;&gt;&amp;&#39;&lt;/a&gt;"
    );
}

/// The verdict first with the JSON's value, a section per quantity, the explanation from the
/// teaching page, run links, figures inline, and nothing from a result unescaped.
#[test]
fn the_comparison_page_leads_with_the_verdict_and_escapes_every_string() {
    let c = comparison("yade<script>alert(1)</script>");
    let fig = Figure {
        caption: "reldiff.svg".into(),
        svg: "<?xml version=\"1.0\"?>\n<svg width=\"10\" height=\"10\"></svg>".into(),
    };
    let dirs = vec![("lammps".to_string(), "lammps/".to_string())];
    let html = comparison_page(&c, &[fig], &dirs, &["liggghts: not installed <apt>".into()]);
    let json: serde_json::Value = serde_json::from_str(&c.to_json()).unwrap();
    let v = json["verdict"].as_str().unwrap();
    assert_eq!(v, "fail", "the planted 1 % stress error fails");
    let at = html.find("id=\"verdict\"").unwrap();
    assert!(at < html.find("<section").unwrap());
    assert!(html.contains(&format!("data-verdict=\"{v}\">Verdict: FAIL</p>")));
    assert!(
        html.contains("<section id=\"q-relaxed-K\">"),
        "one section per quantity"
    );
    assert!(
        html.contains("<section id=\"q-uniaxial-affine\">"),
        "tensors together"
    );
    assert!(html.contains("class=\"why\""), "the teaching page's parts");
    assert!(html.contains("<a href=\"lammps/\">lammps/</a>"));
    assert!(html.contains("<figure class=\"fig\"><svg width=\"10\""));
    assert!(!html.contains("<?xml"));
    assert!(!html.contains("<script>alert"));
    assert!(html.contains("yade&lt;script&gt;alert(1)&lt;/script&gt;"));
    assert!(html.contains("not installed &lt;apt&gt;"));
    assert!(html.contains("table class=\"sortable\""));
    for external in ["http:", "https:", "src=", "<link"] {
        assert!(
            !html.contains(external),
            "{external} in a self-contained page"
        );
    }
    assert_eq!(
        html.matches("<script>").count(),
        1,
        "the one sorting script"
    );
}

#[test]
fn markdown_becomes_sections_with_sortable_tables_and_the_verdict_first() {
    let md =
        "# Title <1>\n\nIntro with `code` and **bold**.\n\n## Results\n\n| p | K |\n|---|---|\n\
              | 1e5 | 2.5e8 |\n| 1e6 | 5.0e8 |\n\n- one\n- two\n\n## Headline\n\n**K/mu**: 1.05 \
              in the band.\nSecond line.\n";
    let html = markdown_page(md, &[], "Headline");
    assert!(html.contains("<title>Title &lt;1&gt;</title>"));
    assert!(html.contains("<p>Intro with <code>code</code> and <b>bold</b>.</p>"));
    assert!(html.contains("<td data-sort=\"1e6\">1e6</td><td data-sort=\"5e8\">5.0e8</td>"));
    assert!(html.contains("<ul><li>one</li><li>two</li></ul>"));
    assert!(html.contains("data-verdict=\"info\">K/mu: 1.05 in the band. Second line.</p>"));
    assert!(html.find("id=\"verdict\"").unwrap() < html.find("<section").unwrap());
    assert!(html.contains("<section id=\"s-Results\">"));
}
