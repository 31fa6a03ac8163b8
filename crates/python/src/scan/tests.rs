//! The scanner's grammar, numbers, refusals, and that no input makes it panic.

use super::*;

const PLAIN: &str = r#"{"format": "closeranks.formation/1", "dim": 2,
    "vehicles": [{"id": 0, "position": [0, 0.5]}, {"position": [-1.5e2, 2], "id": 1}],
    "links": [[0, 1]], "meta": {"a": "]}\"[{", "b": [1, {"c": null}]}}"#;

fn scanned(text: &str) -> Option<(Scan, String)> {
    let s = scan(text.as_bytes())?;
    let rest = String::from_utf8(rest(text.as_bytes(), &s)?).unwrap();
    Some((s, rest))
}

fn positions(text: &str) -> Option<Vec<u64>> {
    let doc = format!(r#"{{"vehicles": [{{"id": 0, "position": [{text}]}}]}}"#);
    Some(
        scan(doc.as_bytes())?
            .coords
            .iter()
            .map(|x| x.to_bits())
            .collect(),
    )
}

#[test]
fn reads_the_plain_document() {
    let (s, rest) = scanned(PLAIN).unwrap();
    assert_eq!(s.ids, [0, 1]);
    assert_eq!(s.coords, [0.0, 0.5, -150.0, 2.0]);
    assert_eq!(s.width, Some(2));
    assert_eq!(s.ends, [0, 1]);
    assert!(rest.contains(r#""vehicles": [],"#) && rest.contains(r#""links": [],"#));
    assert!(rest.ends_with(r#""meta": {"a": "]}\"[{", "b": [1, {"c": null}]}}"#));
    let (_, rest) = scanned(r#" { "links":[] ,"vehicles" : [ ] } "#).unwrap();
    assert_eq!(rest, r#" { "links":[] ,"vehicles" : [] } "#);
    let (s, rest) = scanned("{\"vehicles\":[]}").unwrap();
    assert_eq!(
        (s.ids.len(), s.width, s.links, rest.as_str()),
        (0, None, None, "{\"vehicles\":[]}")
    );
}

#[test]
fn reads_numbers_as_python_does() {
    let bits = |x: f64| vec![x.to_bits()];
    assert_eq!(positions("-0"), Some(bits(0.0)));
    assert_eq!(positions("-0.0"), Some(bits(-0.0)));
    assert_eq!(positions("-0e3"), Some(bits(-0.0)));
    assert_eq!(positions("1E5"), Some(bits(1e5)));
    assert_eq!(positions("1e-400"), Some(bits(0.0)));
    assert_eq!(positions("-1e-400"), Some(bits(-0.0)));
    assert_eq!(positions("0.1"), Some(bits(0.1)));
    assert_eq!(
        positions("12345678901234567890123"),
        Some(bits(1.2345678901234568e22))
    );
    assert_eq!(
        positions("-9223372036854775807"),
        Some(bits(-9.223372036854776e18))
    );
    assert_eq!(positions("1e-99999999999999999999"), Some(bits(0.0)));
    let long = format!("0.{}1e2005", "0".repeat(2000));
    assert_eq!(positions(&long), Some(bits(1e4)));
    for bad in [
        "1e400",
        "-1e400",
        "NaN",
        "Infinity",
        "01",
        "1.",
        ".5",
        "+1",
        "1e",
        "1e+",
        "-",
        "0x1",
        "true",
        "\"1\"",
        "1e99999999999999999999",
    ] {
        assert_eq!(positions(bad), None, "{bad}");
    }
    let id = |t: &str| {
        scan(format!(r#"{{"vehicles": [{{"id": {t}, "position": []}}]}}"#).as_bytes())
            .map(|s| s.ids)
    };
    assert_eq!(id("-0"), Some(vec![0]));
    assert_eq!(id("-9223372036854775808"), Some(vec![i64::MIN]));
    assert_eq!(id("9223372036854775807"), Some(vec![i64::MAX]));
    for bad in [
        "9223372036854775808",
        "-9223372036854775809",
        "1.0",
        "1e2",
        "\"a\"",
        "true",
        "null",
    ] {
        assert_eq!(id(bad), None, "{bad}");
    }
}

#[test]
fn refuses_anything_unusual() {
    let refused = [
        r#"{"vehicl\u0065s": []}"#,
        r#"{"vehicles": [], "link\u0073": []}"#,
        r#"{"vehicles": [], "vehicles": []}"#,
        r#"{"vehicles": [], "links": [], "links": []}"#,
        r#"{"vehicles": [{"id": 0, "id": 1, "position": []}]}"#,
        r#"{"vehicles": [{"id": 0, "position": [], "position": []}]}"#,
        r#"{"vehicles": [{"id": 0, "position": [], "x": 1}]}"#,
        r#"{"vehicles": [{"id": 0}]}"#,
        r#"{"vehicles": [{"id": 0, "position": [1]}, {"id": 1, "position": [1, 2]}]}"#,
        r#"{"vehicles": [{"id": 0, "position": [1,]}]}"#,
        r#"{"vehicles": [{"id": 0, "position": [1]},]}"#,
        r#"{"vehicles": [], "links": [[0, 1],]}"#,
        r#"{"vehicles": [], "links": [[0, 1, 2]]}"#,
        r#"{"vehicles": [], "links": [[0]]}"#,
        r#"{"vehicles": [], "links": {}}"#,
        r#"{"vehicles": [],}"#,
        r#"{"vehicles": [], "x": [1,]}"#,
        r#"{"vehicles": [], "x": "\x"}"#,
        r#"{"vehicles": [], "x": "\u12g4"}"#,
        r#"{"vehicles": [], "x": tru}"#,
        r#"{"vehicles": [], "x": {"a" 1}}"#,
        r#"{"vehicles": [], "x": {1: 1}}"#,
        r#"{"vehicles": []} x"#,
        "\u{feff}{\"vehicles\": []}",
        "{\"vehicles\":\u{a0}[]}",
        "{\"vehicles\": [], \"x\": \"a\tb\"}",
        r#"{"links": []}"#,
        "[]",
        "",
    ];
    for text in refused {
        assert!(scan(text.as_bytes()).is_none(), "{text}");
    }
    let deep = format!(
        r#"{{"vehicles": [], "x": {}{}}}"#,
        "[".repeat(200),
        "]".repeat(200)
    );
    assert!(scan(deep.as_bytes()).is_none());
    let nested = format!(
        r#"{{"vehicles": [], "x": {}{}}}"#,
        "[".repeat(100),
        "]".repeat(100)
    );
    assert!(scan(nested.as_bytes()).is_some());
}

#[test]
fn refuses_every_truncation() {
    for end in 0..PLAIN.len() {
        assert!(scan(&PLAIN.as_bytes()[..end]).is_none(), "{end}");
    }
}

/// A xorshift generator: the tests need no dependency.
fn random(state: &mut u64) -> u64 {
    *state ^= *state << 13;
    *state ^= *state >> 7;
    *state ^= *state << 17;
    *state
}

#[test]
fn never_panics() {
    let mut state = 0x9e37_79b9_7f4a_7c15;
    let alphabet = b"{}[],:\"\\ -+.eE0123456789utrfalsn\x00\xff";
    for _ in 0..20_000 {
        let len = (random(&mut state) % 64) as usize;
        let text: Vec<u8> = (0..len)
            .map(|_| alphabet[(random(&mut state) % alphabet.len() as u64) as usize])
            .collect();
        if let Some(s) = scan(&text) {
            rest(&text, &s).unwrap();
        }
        let mut text = PLAIN.as_bytes().to_vec();
        for _ in 0..1 + random(&mut state) % 3 {
            let at = (random(&mut state) % text.len() as u64) as usize;
            match random(&mut state) % 3 {
                0 => text[at] = alphabet[(random(&mut state) % alphabet.len() as u64) as usize],
                1 => _ = text.remove(at),
                _ => text.insert(at, alphabet[at % alphabet.len()]),
            }
        }
        if let Some(s) = scan(&text) {
            rest(&text, &s).unwrap();
        }
    }
}
