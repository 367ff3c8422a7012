//! Where each key of a scene file is: dotted key paths (`material[0].restitution`) to byte ranges.

use std::cell::OnceCell;
use std::ops::Range;
use toml_edit::{ImDocument, Item, Table, Value};

/// Byte ranges of the keys and values of one parsed file.
pub struct Spans<'a> {
    text: &'a str,
    /// The text parsed again with its spans, at the first error: a valid file never needs it,
    /// and it takes about 18 bytes per byte of text (10 MB for a file listing 10^4 particles).
    doc: OnceCell<Option<ImDocument<&'a str>>>,
}

enum Node<'a> {
    Item(&'a Item),
    Table(&'a Table),
    Value(&'a Value),
}

impl<'a> Spans<'a> {
    /// Indexes `text` (an unparsable text gives no spans).
    pub fn new(text: &'a str) -> Self {
        Spans { text, doc: OnceCell::new() }
    }

    /// Byte range of the value at `path` (or of its key when `key` is true).
    pub fn find(&self, path: &str, key: bool) -> Option<Range<usize>> {
        let doc = self.doc.get_or_init(|| ImDocument::parse(self.text).ok()).as_ref()?;
        let mut node = Node::Table(doc.as_table());
        let mut key_span = None;
        for seg in segments(path) {
            node = match (seg, node) {
                (Seg::Key(k), Node::Table(t)) => {
                    key_span = t.key(k).and_then(|k| k.span());
                    Node::Item(t.get(k)?)
                }
                (Seg::Key(k), Node::Item(Item::Table(t))) => {
                    key_span = t.key(k).and_then(|k| k.span());
                    Node::Item(t.get(k)?)
                }
                (Seg::Key(k), Node::Item(Item::Value(Value::InlineTable(t)))) | (Seg::Key(k), Node::Value(Value::InlineTable(t))) => {
                    key_span = t.key(k).and_then(|k| k.span());
                    Node::Value(t.get(k)?)
                }
                (Seg::Index(i), Node::Item(Item::ArrayOfTables(a))) => {
                    key_span = None;
                    Node::Table(a.get(i)?)
                }
                (Seg::Index(i), Node::Item(Item::Value(Value::Array(a)))) | (Seg::Index(i), Node::Value(Value::Array(a))) => {
                    key_span = None;
                    Node::Value(a.get(i)?)
                }
                _ => return None,
            };
        }
        let value_span = match node {
            Node::Item(i) => i.span(),
            Node::Table(t) => t.span(),
            Node::Value(v) => v.span(),
        };
        if key {
            key_span.or(value_span)
        } else {
            value_span.or(key_span)
        }
    }
}

enum Seg<'p> {
    Key(&'p str),
    Index(usize),
}

fn segments(path: &str) -> Vec<Seg<'_>> {
    let mut v = Vec::new();
    for part in path.split('.') {
        let (name, rest) = part.split_once('[').map(|(a, b)| (a, Some(b))).unwrap_or((part, None));
        if !name.is_empty() {
            v.push(Seg::Key(name));
        }
        if let Some(rest) = rest {
            for idx in rest.split('[') {
                if let Ok(i) = idx.trim_end_matches(']').parse() {
                    v.push(Seg::Index(i));
                }
            }
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_keys_in_arrays_of_tables_and_inline_tables() {
        let text = "[simulation]\nduration = 1.0\n\n[[material]]\nname = \"a\"\n\n[[material]]\nname = \"b\"\nrestitution = 2.0\n\n[[particles]]\nlattice = { min = [0, 0, 0], spacing = -1.0 }\n";
        let s = Spans::new(text);
        let r = s.find("material[1].restitution", false).unwrap();
        assert_eq!(&text[r], "2.0");
        let r = s.find("material[1].restitution", true).unwrap();
        assert_eq!(&text[r], "restitution");
        let r = s.find("particles[0].lattice.spacing", false).unwrap();
        assert_eq!(&text[r], "-1.0");
        let r = s.find("particles[0].lattice.min[2]", false).unwrap();
        assert_eq!(&text[r], "0");
    }
}
