//! A Markdown report (the subset crossdem writes: `#` headings, paragraphs, `- ` lists, pipe
//! tables, `**bold**` and `` `code` ``) as a report.html page: each `##` heading a section, every
//! table sortable, the SVG figures inline in a last section. The summary verdict first: the first
//! paragraph of the section named in `verdict_section` (e.g. "Headline numbers against the
//! paper") is shown at the top, in `#verdict`, and the section stays in its place too.

use super::{escape, figures, page, table, Cell, Figure, Headline, Section};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// `**bold**` and `` `code` `` of one escaped line.
fn inline(text: &str) -> String {
    let mut s = escape(text);
    for (mark, open, close) in [("`", "<code>", "</code>"), ("**", "<b>", "</b>")] {
        let mut out = String::new();
        let mut parts = s.split(mark).peekable();
        let mut inside = false;
        while let Some(p) = parts.next() {
            out.push_str(p);
            if parts.peek().is_some() {
                out.push_str(if inside { close } else { open });
                inside = !inside;
            }
        }
        if inside {
            out.push_str(close);
        }
        s = out;
    }
    s
}

/// The cells of a table line `| a | b |`.
fn cells(line: &str) -> Vec<String> {
    let t = line.trim().trim_start_matches('|').trim_end_matches('|');
    t.split('|').map(|c| c.trim().to_string()).collect()
}

/// The body of a block of Markdown lines (no `##` headings inside) as HTML.
fn blocks(lines: &[&str]) -> String {
    let mut s = String::new();
    let mut k = 0;
    while k < lines.len() {
        let line = lines[k].trim_end();
        if line.trim().is_empty() {
            k += 1;
        } else if line.starts_with('|') {
            let head = cells(line);
            let mut rows = Vec::new();
            k += 1;
            while k < lines.len() && lines[k].starts_with('|') {
                if !lines[k].contains("---") {
                    rows.push(
                        cells(lines[k])
                            .iter()
                            .map(|c| Cell {
                                html: inline(c),
                                sort: c.parse::<f64>().ok().map(|v| format!("{v:e}")),
                            })
                            .collect(),
                    );
                }
                k += 1;
            }
            let head: Vec<&str> = head.iter().map(String::as_str).collect();
            s += &table(&head, rows);
        } else if let Some(item) = line.strip_prefix("- ") {
            s.push_str("<ul>");
            let _ = write!(s, "<li>{}</li>", inline(item));
            k += 1;
            while let Some(item) = lines.get(k).and_then(|l| l.strip_prefix("- ")) {
                let _ = write!(s, "<li>{}</li>", inline(item));
                k += 1;
            }
            s.push_str("</ul>\n");
        } else if let Some(h) = line.strip_prefix("### ") {
            let _ = writeln!(s, "<h3>{}</h3>", inline(h));
            k += 1;
        } else {
            let mut para = vec![line.trim()];
            k += 1;
            while let Some(l) = lines
                .get(k)
                .filter(|l| !l.trim().is_empty() && !l.starts_with('|') && !l.starts_with("- "))
            {
                para.push(l.trim());
                k += 1;
            }
            let _ = writeln!(s, "<p>{}</p>", inline(&para.join(" ")));
        }
    }
    s
}

/// The text of a block of Markdown as plain text (marks removed), one space between lines.
fn plain(lines: &[&str]) -> String {
    let words: Vec<&str> = lines.iter().flat_map(|l| l.split_whitespace()).collect();
    words.join(" ").replace("**", "").replace('`', "")
}

/// The page of a Markdown report: `# title`, then the text before the first `##` as the
/// summary, the first paragraph of the section `verdict_section` also shown first as the verdict, each `##` a section,
/// and the figures last.
pub fn markdown_page(md: &str, figs: &[Figure], verdict_section: &str) -> String {
    let lines: Vec<&str> = md.lines().collect();
    let title = lines
        .iter()
        .find_map(|l| l.strip_prefix("# "))
        .unwrap_or("crossdem report");
    let starts: Vec<usize> = (0..lines.len())
        .filter(|k| lines[*k].starts_with("## "))
        .collect();
    let first = starts.first().copied().unwrap_or(lines.len());
    let intro: Vec<&str> = lines[..first]
        .iter()
        .copied()
        .filter(|l| !l.starts_with("# "))
        .collect();
    let mut sections = Vec::new();
    let mut verdict = Headline {
        text: "no verdict section in report.md".into(),
        value: "info".into(),
    };
    for (i, &at) in starts.iter().enumerate() {
        let end = starts.get(i + 1).copied().unwrap_or(lines.len());
        let name = lines[at][3..].trim();
        let body = &lines[at + 1..end];
        if name == verdict_section {
            let para: Vec<&str> = body
                .iter()
                .copied()
                .skip_while(|l| l.trim().is_empty())
                .take_while(|l| !l.trim().is_empty())
                .collect();
            verdict.text = plain(&para);
        }
        sections.push(Section {
            id: format!("s-{name}"),
            title: name.to_string(),
            body: blocks(body),
        });
    }
    sections.push(Section {
        id: "figures".into(),
        title: "Figures".into(),
        body: figures(figs),
    });
    page(title, &verdict, &blocks(&intro), &sections)
}

/// Write `out` (report.html) from the Markdown report at `md` and the SVG files among `files`
/// (others, such as the PNG twins, are left out). `verdict_section`: as in [`markdown_page`].
pub fn write_markdown(
    md: &Path,
    files: &[PathBuf],
    verdict_section: &str,
    out: &Path,
) -> std::io::Result<PathBuf> {
    let text = std::fs::read_to_string(md)?;
    let figs: Vec<Figure> = files
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "svg"))
        .filter_map(|f| Figure::read(f))
        .collect();
    std::fs::write(out, markdown_page(&text, &figs, verdict_section))?;
    Ok(out.to_path_buf())
}
