//! The first tier of reading a formation file: the two big members, `"vehicles"` and
//! `"links"`, scanned straight from the file's bytes into arrays, so that neither a
//! Python object per vehicle, coordinate and link end is made (orjson's decoding of
//! them took most of a load at 10^6 vehicles) nor any per-element type check is needed.
//! The rest of the document comes back as text with both values replaced by `[]`, for
//! orjson to decode (it is small: format, dim, meta, history, ...).
//!
//! The scan accepts only the plain common shape, in a strict grammar, and gives None
//! for anything else (an escaped key, a repeated key, a string or fractional id, an
//! extra member, a number beyond 64 bits or not finite, invalid JSON): the Python
//! layer then reads the file as before, so every refusal and every unusual acceptance
//! stays what the other tiers make of it. Numbers are read as Python reads them, all
//! correctly rounded: a float literal by `str::parse::<f64>` as by `float()`, an
//! integer literal (a Python int first, then `float(int)`) through `i64` where it fits,
//! so `-0` gives +0.0 and `-0.0` stays -0.0. No input can make it panic.

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use super::{array1, text::table};

/// Deepest nesting of the other members' values the skipper follows (recursively);
/// deeper documents go to the other tiers (which refuse more than 100 levels anyway).
const MAX_DEPTH: usize = 128;

/// What a scan found: the ids, the positions (row-major, `width` per vehicle), the
/// link ends (two per link), and where the two members' values are in the text (to
/// cut them out of the rest).
#[derive(Debug, Default, PartialEq)]
struct Scan {
    ids: Vec<i64>,
    coords: Vec<f64>,
    width: Option<usize>,
    ends: Vec<i64>,
    vehicles: Option<(usize, usize)>,
    links: Option<(usize, usize)>,
}

/// Appends `x`, growing by doubling with a fallible allocation (None: out of memory,
/// the other tiers then decide), so that a huge file cannot abort the process.
fn push<T>(v: &mut Vec<T>, x: T) -> Option<()> {
    if v.len() == v.capacity() {
        v.try_reserve(v.len().max(64)).ok()?;
    }
    v.push(x);
    Some(())
}

/// The value of an integer literal (`-?[0-9]+`, checked by [`Cursor::number`]) when
/// it fits in 64 bits; `-0` is 0. Faster than `str::parse`, which needs a `&str`.
fn int64(text: &[u8]) -> Option<i64> {
    let (negative, digits) = match text {
        [b'-', digits @ ..] => (true, digits),
        digits => (false, digits),
    };
    digits.iter().try_fold(0i64, |v, &d| {
        let (v, d) = (v.checked_mul(10)?, i64::from(char::from(d).to_digit(10)?));
        if negative {
            v.checked_sub(d)
        } else {
            v.checked_add(d)
        }
    })
}

/// A position in the bytes of a JSON text.
struct Cursor<'a> {
    s: &'a [u8],
    i: usize,
}

impl<'a> Cursor<'a> {
    fn peek(&self) -> Option<u8> {
        self.s.get(self.i).copied()
    }

    /// Skips JSON whitespace (space, tab, LF, CR: nothing else, as the standard decoder).
    fn ws(&mut self) {
        while matches!(self.peek(), Some(b' ' | b'\t' | b'\n' | b'\r')) {
            self.i += 1;
        }
    }

    /// Skips whitespace, then consumes `b` or fails.
    fn eat(&mut self, b: u8) -> Option<()> {
        self.ws();
        (self.peek() == Some(b)).then(|| self.i += 1)
    }

    /// Consumes the digits at the cursor; how many.
    fn digits(&mut self) -> usize {
        let start = self.i;
        while matches!(self.peek(), Some(b'0'..=b'9')) {
            self.i += 1;
        }
        self.i - start
    }

    /// A JSON number, `-?(0|[1-9][0-9]*)(\.[0-9]+)?([eE][+-]?[0-9]+)?`, after
    /// whitespace: its text and whether it is an integer literal (a Python int).
    fn number(&mut self) -> Option<(&'a [u8], bool)> {
        self.ws();
        let start = self.i;
        if self.peek() == Some(b'-') {
            self.i += 1;
        }
        match self.peek() {
            Some(b'0') => self.i += 1,
            Some(b'1'..=b'9') => _ = self.digits(),
            _ => return None,
        }
        let mut integer = true;
        if self.peek() == Some(b'.') {
            self.i += 1;
            integer = false;
            (self.digits() > 0).then_some(())?;
        }
        if matches!(self.peek(), Some(b'e' | b'E')) {
            self.i += 1;
            integer = false;
            if matches!(self.peek(), Some(b'+' | b'-')) {
                self.i += 1;
            }
            (self.digits() > 0).then_some(())?;
        }
        Some((&self.s[start..self.i], integer))
    }

    /// An integer literal within 64 bits (an id or a link end).
    fn integer(&mut self) -> Option<i64> {
        match self.number()? {
            (text, true) => int64(text),
            _ => None,
        }
    }

    /// A finite coordinate as Python reads it: a float literal by `float()`, an integer
    /// literal as `float(int(text))` (so `-0` is +0.0), both correctly rounded (as is
    /// Rust's `i64 as f64`).
    fn coordinate(&mut self) -> Option<f64> {
        let (text, integer) = self.number()?;
        let x = match integer.then(|| int64(text)).flatten() {
            Some(v) => v as f64,
            None => std::str::from_utf8(text).ok()?.parse().ok()?,
        };
        x.is_finite().then_some(x)
    }

    /// A JSON string after whitespace (escapes checked, no control characters): the
    /// bytes between its quotes, as written. UTF-8 is left to orjson, which decodes
    /// every string this is used on.
    fn string(&mut self) -> Option<&'a [u8]> {
        self.eat(b'"')?;
        let start = self.i;
        loop {
            match self.peek()? {
                b'"' => break,
                b'\\' => {
                    self.i += 1;
                    match self.peek()? {
                        b'"' | b'\\' | b'/' | b'b' | b'f' | b'n' | b'r' | b't' => {}
                        b'u' => {
                            let hex = self.s.get(self.i + 1..self.i + 5)?;
                            hex.iter().all(u8::is_ascii_hexdigit).then_some(())?;
                            self.i += 4;
                        }
                        _ => return None,
                    }
                }
                0..=0x1f => return None,
                _ => {}
            }
            self.i += 1;
        }
        self.i += 1;
        Some(&self.s[start..self.i - 1])
    }

    /// The items of an array or object whose opening bracket was consumed, each read
    /// by `item`, separated by commas (none trailing), up to `close`.
    fn sequence(&mut self, close: u8, mut item: impl FnMut(&mut Self) -> Option<()>) -> Option<()> {
        self.ws();
        if self.peek() == Some(close) {
            self.i += 1;
            return Some(());
        }
        loop {
            item(self)?;
            self.ws();
            match self.peek()? {
                b',' => self.i += 1,
                b if b == close => {
                    self.i += 1;
                    return Some(());
                }
                _ => return None,
            }
        }
    }

    /// Skips one JSON value of any kind, checking its grammar.
    fn value(&mut self, depth: usize) -> Option<()> {
        self.ws();
        let word = |c: &mut Self, w: &[u8]| c.s[c.i..].starts_with(w).then(|| c.i += w.len());
        match self.peek()? {
            b'{' | b'[' if depth >= MAX_DEPTH => None,
            b'{' => {
                self.i += 1;
                self.sequence(b'}', |c| {
                    c.string()?;
                    c.eat(b':')?;
                    c.value(depth + 1)
                })
            }
            b'[' => {
                self.i += 1;
                self.sequence(b']', |c| c.value(depth + 1))
            }
            b'"' => self.string().map(drop),
            b't' => word(self, b"true"),
            b'f' => word(self, b"false"),
            b'n' => word(self, b"null"),
            _ => self.number().map(drop),
        }
    }
}

/// The vehicles' array: `[` vehicle objects `]`.
fn vehicles(c: &mut Cursor<'_>, scan: &mut Scan) -> Option<()> {
    c.eat(b'[')?;
    c.sequence(b']', |c| vehicle(c, scan))
}

/// One `{"id": <integer>, "position": [<numbers>]}`, the members in either order, each
/// once and nothing else; every position as long as the first.
fn vehicle(c: &mut Cursor<'_>, scan: &mut Scan) -> Option<()> {
    c.eat(b'{')?;
    let (mut id, mut width) = (None, None);
    c.sequence(b'}', |c| {
        let key = c.string()?;
        c.eat(b':')?;
        match key {
            b"id" if id.is_none() => id = Some(c.integer()?),
            b"position" if width.is_none() => width = Some(position(c, &mut scan.coords)?),
            _ => return None,
        }
        Some(())
    })?;
    let (id, width) = (id?, width?);
    (*scan.width.get_or_insert(width) == width).then_some(())?;
    push(&mut scan.ids, id)
}

/// A position, `[` numbers `]`, appended to `coords`; how many numbers.
fn position(c: &mut Cursor<'_>, coords: &mut Vec<f64>) -> Option<usize> {
    c.eat(b'[')?;
    let start = coords.len();
    c.sequence(b']', |c| push(coords, c.coordinate()?))?;
    Some(coords.len() - start)
}

/// The links' array, `[` `[` integer `,` integer `]` ... `]`, its ends appended to `ends`.
fn links(c: &mut Cursor<'_>, ends: &mut Vec<i64>) -> Option<()> {
    c.eat(b'[')?;
    c.sequence(b']', |c| {
        c.eat(b'[')?;
        let a = c.integer()?;
        c.eat(b',')?;
        let b = c.integer()?;
        c.eat(b']')?;
        push(ends, a)?;
        push(ends, b)
    })
}

/// One member of the top-level object. `"vehicles"` and `"links"` count only as
/// written, without escapes; any other key with an escape might decode to one of them,
/// so it is left to the other tiers, as is a repeated `"vehicles"` or `"links"`.
fn member(c: &mut Cursor<'_>, scan: &mut Scan) -> Option<()> {
    let key = c.string()?;
    c.eat(b':')?;
    c.ws();
    let start = c.i;
    match key {
        b"vehicles" if scan.vehicles.is_none() => {
            vehicles(c, scan)?;
            scan.vehicles = Some((start, c.i));
        }
        b"links" if scan.links.is_none() => {
            links(c, &mut scan.ends)?;
            scan.links = Some((start, c.i));
        }
        b"vehicles" | b"links" => return None,
        k if k.contains(&b'\\') => return None,
        _ => c.value(1)?,
    }
    Some(())
}

/// The scan of a whole document: one JSON object with a `"vehicles"` member, nothing
/// but whitespace after it.
fn scan(s: &[u8]) -> Option<Scan> {
    let mut c = Cursor { s, i: 0 };
    let mut scan = Scan::default();
    c.eat(b'{')?;
    c.sequence(b'}', |c| member(c, &mut scan))?;
    c.ws();
    (c.i == s.len() && scan.vehicles.is_some()).then_some(scan)
}

/// The text `s` with the values of `"vehicles"` and `"links"` each replaced by `[]`.
fn rest(s: &[u8], scan: &Scan) -> Option<Vec<u8>> {
    let mut spans = [scan.vehicles, scan.links];
    spans.sort_unstable();
    let cut: usize = spans.iter().flatten().map(|(start, end)| end - start).sum();
    let mut out = Vec::new();
    out.try_reserve_exact(s.len() - cut + 4).ok()?;
    let mut at = 0;
    for (start, end) in spans.into_iter().flatten() {
        out.extend_from_slice(&s[at..start]);
        out.extend_from_slice(b"[]");
        at = end;
    }
    out.extend_from_slice(&s[at..]);
    Some(out)
}

/// (the rest of the text, the ids, the (n, k) positions, the (m, 2) link ends, whether
/// the ids are exactly 0..n-1).
type Scanned<'py> = (
    Bound<'py, PyBytes>,
    Bound<'py, PyArray1<i64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<i64>>,
    bool,
);

/// The bytes of a formation file as (the rest of the document, ids, positions, link
/// ends, ids 0..n-1) when it has the plain common shape; None for anything else. The
/// scan runs without the GIL.
#[pyfunction]
fn scan_formation<'py>(py: Python<'py>, data: &[u8]) -> PyResult<Option<Scanned<'py>>> {
    let found = py.detach(|| {
        let scan = scan(data)?;
        let rest = rest(data, &scan)?;
        let range = scan.ids.iter().zip(0..).all(|(&id, i)| id == i);
        Some((scan, rest, range))
    });
    let Some((scan, rest, range)) = found else {
        return Ok(None);
    };
    let ids = array1(py, &scan.ids)?;
    let positions = table(py, &scan.coords, scan.width.unwrap_or(0))?;
    let ends = table(py, &scan.ends, 2)?;
    Ok(Some((PyBytes::new(py, &rest), ids, positions, ends, range)))
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(scan_formation, m)?)?;
    Ok(())
}

#[cfg(test)]
mod tests;
