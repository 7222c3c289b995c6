//! Mapping between dotted key paths (`world.obstacles[2].radius`) and
//! positions (line, column) in the TOML text, so that every error names both.

use std::ops::Range;
use std::sync::Arc;

use toml::Spanned;
use toml::de::{DeTable, DeValue};

/// Origin and text of a parsed scenario (not part of the schema).
#[derive(Clone, Debug, Default)]
pub(crate) struct SourceInfo {
    /// File name or other label (`<built-in forest>`, `--set`).
    pub origin: String,
    /// The TOML text, when the scenario was parsed from one.
    pub text: Option<Arc<str>>,
    /// Keys changed after parsing, with the override that changed them
    /// (`--set weights.w_t=2`): their file position is stale.
    pub overridden: Vec<(String, String)>,
}

/// Two scenarios are equal when their contents are, wherever they came from.
impl PartialEq for SourceInfo {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// 1-based line and column (in characters) of byte `offset` in `text`.
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..floor_char_boundary(text, offset)];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let col = before[line_start..].chars().count() + 1;
    (line, col)
}

fn floor_char_boundary(text: &str, mut i: usize) -> usize {
    while i > 0 && !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// One segment of a dotted key path.
#[derive(Debug, PartialEq)]
pub(crate) enum Segment<'a> {
    Key(&'a str),
    Index(usize),
}

/// Splits `a.b[2].c` into `a`, `b`, `[2]`, `c`.
pub(crate) fn segments(path: &str) -> Vec<Segment<'_>> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let (name, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if !name.is_empty() {
            out.push(Segment::Key(name));
        }
        while let Some(close) = rest.find(']') {
            if let Ok(i) = rest[1..close].parse() {
                out.push(Segment::Index(i));
            }
            rest = &rest[close + 1..];
        }
    }
    out
}

/// Position of `path` in `text`: the start of its key (or of the array
/// element), else that of its deepest ancestor present in the text (not the
/// document root). `None` when nothing of the path is in the text.
pub(crate) fn locate(text: &str, path: &str) -> Option<(usize, usize)> {
    let doc = DeTable::parse(text).ok()?;
    let mut table: Option<&DeTable<'_>> = Some(doc.get_ref());
    let mut value: Option<&Spanned<DeValue<'_>>> = None;
    let mut best: Option<Range<usize>> = None;
    for seg in segments(path) {
        let next = match (seg, table, value) {
            (Segment::Key(k), Some(t), _) => t.get_key_value(k).map(|(key, v)| (key.span(), v)),
            (Segment::Index(i), _, Some(v)) => match v.get_ref() {
                DeValue::Array(a) => a.get(i).map(|e| (e.span(), e)),
                _ => None,
            },
            _ => None,
        };
        let Some((span, v)) = next else { break };
        best = Some(span);
        value = Some(v);
        table = match v.get_ref() {
            DeValue::Table(t) => Some(t),
            _ => None,
        };
    }
    best.map(|s| line_col(text, s.start))
}

/// The dotted path of the most specific key whose key or value span
/// contains byte `offset` (deserialization errors carry only a span).
pub(crate) fn key_at(text: &str, offset: usize) -> Option<String> {
    let doc = DeTable::parse(text).ok()?;
    let mut best: Option<(String, usize)> = None;
    walk_table(doc.get_ref(), "", offset, &mut best);
    best.map(|(p, _)| p)
}

fn consider(
    path: String,
    spans: &[Range<usize>],
    offset: usize,
    best: &mut Option<(String, usize)>,
) {
    for s in spans {
        let hit = s.contains(&offset) || (s.is_empty() && s.start == offset);
        let len = s.end - s.start;
        if hit && best.as_ref().is_none_or(|(_, l)| len <= *l) {
            *best = Some((path.clone(), len));
        }
    }
}

fn walk_table(t: &DeTable<'_>, prefix: &str, offset: usize, best: &mut Option<(String, usize)>) {
    for (k, v) in t.iter() {
        let path = if prefix.is_empty() {
            k.get_ref().to_string()
        } else {
            format!("{prefix}.{}", k.get_ref())
        };
        consider(path.clone(), &[k.span(), v.span()], offset, best);
        walk_value(v, &path, offset, best);
    }
}

fn walk_value(
    v: &Spanned<DeValue<'_>>,
    path: &str,
    offset: usize,
    best: &mut Option<(String, usize)>,
) {
    match v.get_ref() {
        DeValue::Table(t) => walk_table(t, path, offset, best),
        DeValue::Array(a) => {
            for (i, e) in a.iter().enumerate() {
                let p = format!("{path}[{i}]");
                consider(p.clone(), &[e.span()], offset, best);
                walk_value(e, &p, offset, best);
            }
        }
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_col_counts_from_one() {
        let t = "a = 1\nbb = 2\n";
        assert_eq!(line_col(t, 0), (1, 1));
        assert_eq!(line_col(t, 6), (2, 1));
        assert_eq!(line_col(t, 9), (2, 4));
    }

    #[test]
    fn segments_split_indices() {
        assert_eq!(
            segments("world.obstacles[2].radius"),
            vec![
                Segment::Key("world"),
                Segment::Key("obstacles"),
                Segment::Index(2),
                Segment::Key("radius")
            ]
        );
    }

    #[test]
    fn locate_finds_keys_elements_and_ancestors() {
        let t = "[a]\nx = 1\n  y = [1, 2]\n[[b]]\nz = 1\n[[b]]\nz = 2\n";
        assert_eq!(locate(t, "a.x"), Some((2, 1)));
        assert_eq!(locate(t, "a.y"), Some((3, 3)));
        assert_eq!(locate(t, "a.y[1]"), Some((3, 11)));
        assert_eq!(locate(t, "b[1].z"), Some((7, 1)));
        // Missing key: falls back to its section.
        assert_eq!(locate(t, "a.w"), Some((1, 2)));
        assert_eq!(locate(t, "c.w"), None);
    }

    #[test]
    fn key_at_finds_the_innermost_key() {
        let t = "[a]\nx = 1\ny = [1, 2]\n";
        let off = t.find("2]").unwrap();
        assert_eq!(key_at(t, off).as_deref(), Some("a.y[1]"));
        assert_eq!(key_at(t, t.find('x').unwrap()).as_deref(), Some("a.x"));
    }
}
