//! `report.html`: one self-contained page (inline CSS, inline SVG figures, a small inline script
//! that sorts tables; no network, no external file but the relative links to run directories).
//! The verdict comes first, in the element `#verdict` whose `data-verdict` is the JSON's value.
//! Every string from a result or a file is HTML-escaped ([`escape`]).
//!
//! [`write_comparison`] writes the page of a comparison (`validate`); [`write_markdown`] turns a
//! Markdown report (`paper`'s report.md) into the page, with its SVG figures inline.

mod comparison;
mod markdown;
#[cfg(test)]
mod tests;

pub use comparison::{comparison_page, write_comparison};
pub use markdown::{markdown_page, write_markdown};

use std::fmt::Write as _;

/// A figure shown inline: its caption and the SVG document's text.
#[derive(Debug, Clone)]
pub struct Figure {
    /// Caption (plain text).
    pub caption: String,
    /// The SVG (an `<?xml?>` prologue is dropped).
    pub svg: String,
}

impl Figure {
    /// The SVG file at `path` as a figure captioned with its file name; `None` if unreadable.
    pub fn read(path: &std::path::Path) -> Option<Figure> {
        let svg = std::fs::read_to_string(path).ok()?;
        let caption = path.file_name()?.to_string_lossy().into_owned();
        Some(Figure { caption, svg })
    }
}

/// `s` with `&`, `<`, `>`, `"` and `'` escaped: safe as element text and as an attribute value.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// A table cell: its HTML (already escaped) and an optional sort key (a number, say).
pub struct Cell {
    /// Inner HTML.
    pub html: String,
    /// What the table sorts by instead of the text.
    pub sort: Option<String>,
}

impl Cell {
    /// A cell of plain text (escaped here).
    pub fn text(s: &str) -> Cell {
        Cell {
            html: escape(s),
            sort: None,
        }
    }

    /// A cell showing `shown` that sorts by the number `v` (absent numbers sort first).
    pub fn number(shown: &str, v: Option<f64>) -> Cell {
        Cell {
            html: escape(shown),
            sort: Some(v.map_or("-1e308".to_string(), |v| format!("{v:e}"))),
        }
    }
}

/// A sortable table (click a header) with the given headers and rows.
pub fn table(headers: &[&str], rows: Vec<Vec<Cell>>) -> String {
    let mut s = String::from("<table class=\"sortable\"><thead><tr>");
    for h in headers {
        let _ = write!(s, "<th title=\"click to sort\">{}</th>", escape(h));
    }
    s.push_str("</tr></thead><tbody>\n");
    for row in rows {
        s.push_str("<tr>");
        for c in row {
            match c.sort {
                Some(k) => {
                    let _ = write!(s, "<td data-sort=\"{}\">{}</td>", escape(&k), c.html);
                }
                None => {
                    let _ = write!(s, "<td>{}</td>", c.html);
                }
            }
        }
        s.push_str("</tr>\n");
    }
    s.push_str("</tbody></table>\n");
    s
}

/// The figures as `<figure>` elements with the SVG inline.
pub fn figures(figs: &[Figure]) -> String {
    let mut s = String::new();
    for f in figs {
        let svg = f.svg.find("<svg").map_or("", |k| &f.svg[k..]);
        let _ = writeln!(
            s,
            "<figure class=\"fig\">{svg}<figcaption>{}</figcaption></figure>",
            escape(&f.caption)
        );
    }
    s
}

/// One section of a page: an anchor id, a title (plain text) and its body (HTML).
pub struct Section {
    /// Anchor (made safe here).
    pub id: String,
    /// Title, plain text.
    pub title: String,
    /// Body, HTML.
    pub body: String,
}

/// The verdict shown first: the text and the JSON value it stands for.
pub struct Headline {
    /// What the page says (plain text).
    pub text: String,
    /// The value in the report's JSON (`data-verdict`), also the CSS class.
    pub value: String,
}

const STYLE: &str =
    "body{font-family:system-ui,'DejaVu Sans',sans-serif;margin:0 auto;max-width:1100px;\
padding:1em 2em;color:#222;line-height:1.4}h1{font-size:1.5em}h2{border-bottom:1px solid #ccc;\
margin-top:2em}table{border-collapse:collapse;margin:.5em 0;font-size:.9em}th,td{border:1px solid \
#ccc;padding:.2em .5em;text-align:left;vertical-align:top}th{background:#f0f0f0;cursor:pointer}\
th[aria-sort=ascending]::after{content:' \\25B2'}th[aria-sort=descending]::after{content:' \\25BC'}\
#verdict{font-size:1.3em;font-weight:bold;padding:.5em 1em;border-radius:4px}\
.v-pass{background:#d8f0d8}.v-marginal{background:#fbe9c8}.v-fail{background:#f8d0d0}\
.v-not_available,.v-info{background:#e4e8f0}figure{margin:1em 0}figure svg{max-width:100%;\
height:auto;border:1px solid #ddd}figcaption{font-size:.85em;color:#555}code{background:#f4f4f4;\
padding:0 .2em}nav ul{columns:3;font-size:.85em}.why{color:#444;font-size:.9em}";

const SORT_SCRIPT: &str = "document.querySelectorAll('table.sortable th').forEach(function(th){\
th.addEventListener('click',function(){var t=th.closest('table'),b=t.tBodies[0],\
i=Array.prototype.indexOf.call(th.parentNode.children,th),\
asc=th.getAttribute('aria-sort')!=='ascending';\
t.querySelectorAll('th').forEach(function(h){h.removeAttribute('aria-sort');});\
th.setAttribute('aria-sort',asc?'ascending':'descending');\
function key(r){var c=r.cells[i];if(!c){return '';}var s=c.getAttribute('data-sort');\
var v=s!==null?s:c.textContent.trim();var n=v===''?NaN:Number(v);return isNaN(n)?v.toLowerCase():n;}\
var rows=Array.prototype.slice.call(b.rows);rows.sort(function(x,y){var p=key(x),q=key(y);\
var r=(typeof p==='number'&&typeof q==='number')?p-q:String(p).localeCompare(String(q));\
return asc?r:-r;});rows.forEach(function(r){b.appendChild(r);});});});";

/// A safe anchor id: letters, digits and `-` only.
fn anchor(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect()
}

/// The whole page: title, the verdict, a summary (HTML), a table of contents and the sections.
pub fn page(title: &str, verdict: &Headline, summary: &str, sections: &[Section]) -> String {
    let mut s = String::new();
    let _ = write!(
        s,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\
         <title>{t}</title><style>{STYLE}</style></head>\n<body>\n<h1>{t}</h1>\n\
         <p id=\"verdict\" class=\"v-{c}\" data-verdict=\"{v}\">{text}</p>\n{summary}\n",
        t = escape(title),
        c = anchor(&verdict.value),
        v = escape(&verdict.value),
        text = escape(&verdict.text),
    );
    s.push_str("<nav><ul>");
    for sec in sections {
        let _ = write!(
            s,
            "<li><a href=\"#{}\">{}</a></li>",
            anchor(&sec.id),
            escape(&sec.title)
        );
    }
    s.push_str("</ul></nav>\n");
    for sec in sections {
        let _ = write!(
            s,
            "<section id=\"{}\"><h2>{}</h2>\n{}</section>\n",
            anchor(&sec.id),
            escape(&sec.title),
            sec.body
        );
    }
    let _ = write!(s, "<script>{SORT_SCRIPT}</script>\n</body></html>\n");
    s
}
