//! The number lists of a scene's `[[particles]]` tables (`positions`, `velocities`,
//! `angular-velocities`, `radii`) read straight from the text.
//!
//! The TOML crate builds a document of the whole file before serde reads it: about 1 kB for
//! each listed position, 10 MB for 10^4 of them, more than the run itself then holds. [`lift`]
//! reads each list written plainly (numbers, commas, brackets, spaces, comments) and blanks it
//! to `[ ]` of the same length in a copy of the text, which the TOML crate then reads as an
//! empty list; byte offsets, and so error positions, stay those of the file. A list in any
//! other form (underscores, `inf`, a list of the wrong shape...) is left for the TOML crate and
//! its messages.

use super::raw::RawParticles;

/// One list read from the text.
pub(super) struct List {
    /// Which `[[particles]]` table (0 for the file's first).
    table: usize,
    /// Its key.
    key: Key,
    /// Its numbers, in order (three per entry for a list of vectors).
    values: Vec<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Key {
    Positions,
    Velocities,
    AngularVelocities,
    Radii,
}

impl Key {
    fn of(name: &str) -> Option<Key> {
        match name {
            "positions" => Some(Key::Positions),
            "velocities" => Some(Key::Velocities),
            "angular-velocities" => Some(Key::AngularVelocities),
            "radii" => Some(Key::Radii),
            _ => None,
        }
    }
    /// Numbers per entry.
    fn width(self) -> usize {
        if self == Key::Radii {
            1
        } else {
            3
        }
    }
}

/// The scene text with its plain particle lists blanked, and the lists.
pub(super) struct Lifted {
    pub text: String,
    pub lists: Vec<List>,
}

/// Reads every plainly written particle list of `text` (see the module's comment); `None` if it
/// has none.
pub(super) fn lift(text: &str) -> Option<Lifted> {
    let b = text.as_bytes();
    let mut lists = vec![];
    let mut blanks: Vec<(usize, usize)> = vec![];
    let mut table: Option<usize> = None; // the current `[[particles]]` table, if in one
    let mut tables = 0;
    let mut i = 0;
    while i < b.len() {
        i = skip_space(b, i, true);
        if i >= b.len() {
            break;
        }
        if b[i] == b'[' {
            // a table header: `[[name]]` or `[name]`, to the end of its line
            let end = line_end(b, i);
            let header = text[i..end].split('#').next().unwrap_or("").trim();
            table = None;
            if let Some(name) = header.strip_prefix("[[").and_then(|h| h.strip_suffix("]]")) {
                if name.trim() == "particles" {
                    table = Some(tables);
                    tables += 1;
                }
            }
            i = end;
            continue;
        }
        // a key, `=`, a value
        let Some(eq) = key_end(b, i) else { break };
        let key = text[i..eq].trim();
        let v = skip_space(b, eq + 1, false);
        if let (Some(t), Some(k), Some(b'[')) = (table, Key::of(key), b.get(v)) {
            if let Some((values, end)) = numbers(text, v, k.width()) {
                lists.push(List { table: t, key: k, values });
                blanks.push((v + 1, end - 1));
                i = end;
                continue;
            }
        }
        i = value_end(b, v);
    }
    if lists.is_empty() {
        return None;
    }
    let mut out = text.as_bytes().to_vec();
    for (s, e) in blanks {
        for c in &mut out[s..e] {
            if *c != b'\n' && *c != b'\r' {
                *c = b' ';
            }
        }
    }
    // only ASCII bytes of the lists were replaced, by ASCII spaces
    let text = String::from_utf8(out).unwrap_or_else(|_| text.to_string());
    Some(Lifted { text, lists })
}

/// Puts the lists into the tables the TOML crate read from the blanked text. False if a list's
/// key is not there as an empty list (the text was not what [`lift`] took it for).
pub(super) fn put(particles: &mut [RawParticles], lists: Vec<List>) -> bool {
    let triples = |v: &[f64]| v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    lists.into_iter().all(|l| {
        let Some(p) = particles.get_mut(l.table) else { return false };
        match l.key {
            Key::Positions => fill(&mut p.positions, triples(&l.values)),
            Key::Velocities => fill(&mut p.velocities, triples(&l.values)),
            Key::AngularVelocities => fill(&mut p.angular_velocities, triples(&l.values)),
            Key::Radii => fill(&mut p.radii, l.values),
        }
    })
}

/// Puts `values` in `slot` if the TOML crate left it an empty list; else false.
fn fill<T>(slot: &mut Option<Vec<T>>, values: Vec<T>) -> bool {
    let empty = slot.as_ref().is_some_and(|v| v.is_empty());
    if empty {
        *slot = Some(values);
    }
    empty
}

/// Past spaces and tabs, comments and (if `newlines`) line ends.
fn skip_space(b: &[u8], mut i: usize, newlines: bool) -> usize {
    while i < b.len() {
        match b[i] {
            b' ' | b'\t' => i += 1,
            b'\r' | b'\n' if newlines => i += 1,
            b'#' if newlines => i = line_end(b, i),
            _ => break,
        }
    }
    i
}

fn line_end(b: &[u8], i: usize) -> usize {
    b[i..].iter().position(|&c| c == b'\n').map_or(b.len(), |p| i + p)
}

/// The `=` after the key starting at `i` (quoted keys may hold `=`), or `None` at a line end.
fn key_end(b: &[u8], mut i: usize) -> Option<usize> {
    while i < b.len() {
        match b[i] {
            b'=' => return Some(i),
            b'"' | b'\'' => i = string_end(b, i),
            b'\n' => return None,
            _ => i += 1,
        }
    }
    None
}

/// Just past the string (basic, literal or multi-line) opening at `i`.
fn string_end(b: &[u8], i: usize) -> usize {
    let q = b[i];
    let multi = b.len() >= i + 3 && b[i + 1] == q && b[i + 2] == q;
    let mut j = if multi { i + 3 } else { i + 1 };
    while j < b.len() {
        if b[j] == b'\\' && q == b'"' {
            j += 2;
        } else if b[j] == q {
            if !multi {
                return j + 1;
            }
            if b.len() >= j + 3 && b[j + 1] == q && b[j + 2] == q {
                // up to two more quotes may close a multi-line string (`""""` ends in `"`)
                let mut k = j + 3;
                while k < b.len() && k < j + 5 && b[k] == q {
                    k += 1;
                }
                return k;
            }
            j += 1;
        } else if b[j] == b'\n' && !multi {
            return j;
        } else {
            j += 1;
        }
    }
    b.len()
}

/// Just past the value starting at `i`: a string, a list or inline table (nested, over lines),
/// or a bare value to the end of its line or a comment.
fn value_end(b: &[u8], mut i: usize) -> usize {
    let mut depth = 0usize;
    while i < b.len() {
        match b[i] {
            b'"' | b'\'' => i = string_end(b, i),
            b'[' | b'{' => {
                depth += 1;
                i += 1;
            }
            b']' | b'}' => {
                depth = depth.saturating_sub(1);
                i += 1;
            }
            b'#' => i = line_end(b, i),
            b'\n' if depth == 0 => return i,
            _ => i += 1,
        }
    }
    i
}

/// A plain list at `i` (its `[`): with `width` 1, `[x, y, ...]`; with 3, `[[x, y, z], ...]`.
/// Its numbers and the index just past its `]`, or `None` if it is not written plainly.
fn numbers(text: &str, i: usize, width: usize) -> Option<(Vec<f64>, usize)> {
    let b = text.as_bytes();
    let mut out = vec![];
    let mut j = skip_space(b, i + 1, true);
    loop {
        if b.get(j) == Some(&b']') {
            return Some((out, j + 1));
        }
        if width == 1 {
            let (x, e) = number(text, j)?;
            out.push(x);
            j = e;
        } else {
            if b.get(j) != Some(&b'[') {
                return None;
            }
            j = skip_space(b, j + 1, true);
            for k in 0..width {
                let (x, e) = number(text, j)?;
                out.push(x);
                j = skip_space(b, e, true);
                if k + 1 < width {
                    if b.get(j) != Some(&b',') {
                        return None;
                    }
                    j = skip_space(b, j + 1, true);
                }
            }
            if b.get(j) == Some(&b',') {
                j = skip_space(b, j + 1, true);
            }
            if b.get(j) != Some(&b']') {
                return None;
            }
            j += 1;
        }
        j = skip_space(b, j, true);
        match b.get(j) {
            Some(b',') => j = skip_space(b, j + 1, true),
            Some(b']') => {}
            _ => return None,
        }
    }
}

/// A number at `i` in the plain TOML form `[+-]?(0|[1-9][0-9]*)(.[0-9]+)?([eE][+-]?[0-9]+)?`,
/// read as the TOML crate reads it, and the index past it; `None` for any other form.
fn number(text: &str, i: usize) -> Option<(f64, usize)> {
    let b = text.as_bytes();
    let digits = |mut j: usize| {
        let s = j;
        while j < b.len() && b[j].is_ascii_digit() {
            j += 1;
        }
        (j > s).then_some(j)
    };
    let mut j = i;
    if matches!(b.get(j), Some(b'+' | b'-')) {
        j += 1;
    }
    let int_start = j;
    j = digits(j)?;
    if b[int_start] == b'0' && j > int_start + 1 {
        return None; // TOML forbids leading zeros
    }
    let mut float = false;
    if b.get(j) == Some(&b'.') {
        j = digits(j + 1)?;
        float = true;
    }
    if matches!(b.get(j), Some(b'e' | b'E')) {
        j += 1;
        if matches!(b.get(j), Some(b'+' | b'-')) {
            j += 1;
        }
        j = digits(j)?;
        float = true;
    }
    if matches!(b.get(j), Some(c) if c.is_ascii_alphanumeric() || *c == b'_' || *c == b'.') {
        return None;
    }
    let s = &text[i..j];
    // an integer is a TOML integer, made a number as serde makes an i64 one (-0 is 0)
    let x = if float { s.parse::<f64>().ok()? } else { s.parse::<i64>().ok()? as f64 };
    Some((x, j))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn raw(text: &str) -> super::super::raw::RawScene {
        toml::from_str(text).unwrap()
    }

    const HEAD: &str = "[simulation]\nduration = 1.0\n";

    #[test]
    fn plain_lists_are_read_as_the_toml_crate_reads_them() {
        let body = "[[particles]]\nmaterial = \"a\" # x\npositions = [\n  [1.0e-3, -2, 0.5], # a comment\n  [+3E+2, -0, 0],\n]\n\
                    radii = [1e-3, 2]\nvelocities=[[0,0,1]]\n[[particles]]\nmaterial = \"b\"\nangular-velocities = [ ]\n";
        let text = format!("{HEAD}{body}");
        let l = lift(&text).expect("the lists are read");
        assert_eq!(l.text.len(), text.len());
        assert_eq!(l.text.lines().count(), text.lines().count());
        assert_eq!(l.lists.len(), 4);
        let mut got = raw(&l.text);
        assert!(put(&mut got.particles, l.lists));
        let want = raw(&text);
        for (g, w) in got.particles.iter().zip(&want.particles) {
            let bits = |v: &Option<Vec<[f64; 3]>>| v.as_ref().map(|v| v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>());
            assert_eq!(bits(&g.positions), bits(&w.positions));
            assert_eq!(bits(&g.velocities), bits(&w.velocities));
            assert_eq!(bits(&g.angular_velocities), bits(&w.angular_velocities));
            assert_eq!(g.radii, w.radii);
        }
    }

    #[test]
    fn other_forms_are_left_to_the_toml_crate() {
        for list in [
            "[[1_000.0, 0, 0]]",
            "[[inf, 0, 0]]",
            "[[1.0, 0]]",
            "[[1.0, 0, 0, 0]]",
            "[[01.0, 0, 0]]",
            "[[1., 0, 0]]",
            "[[.5, 0, 0]]",
            "[[\"1\", 0, 0]]",
            "[[99999999999999999999, 0, 0]]",
            "[1.0, 2.0]",
        ] {
            let text = format!("{HEAD}[[particles]]\nmaterial = \"a\"\npositions = {list}\n");
            // nothing read, so the TOML crate reads the text as it is
            assert!(lift(&text).is_none(), "{list}");
        }
    }

    #[test]
    fn only_particle_tables_at_statement_starts_are_read() {
        let text = format!(
            "{HEAD}name = \"\"\"\n[[particles]]\npositions = [[1, 2, 3]]\n\"\"\"\n[[insert]]\npositions = [[1, 2, 3]]\n\
             [[particles]]\nnote = ['positions = [[1, 2, 3]]', \"x\"]\nradii = [1.0]\n"
        );
        let l = lift(&text).expect("the radii are read");
        assert_eq!(l.lists.len(), 1);
        assert_eq!((l.lists[0].table, l.lists[0].key), (0, Key::Radii));
    }
}
