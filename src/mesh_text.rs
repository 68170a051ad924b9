//! Line-level parsing and diagnostics for the text mesh formats.
//!
//! ASCII STL is parsed here rather than by `stl_io` because its errors carry no line number,
//! and users fixing an exported file need one. For OBJ, `tobj` parses; when it fails, this
//! module finds the offending line.

use glam::Vec3;

type Parsed = (Vec<Vec3>, Vec<[u32; 3]>);

/// Parses ASCII STL (`solid … facet normal … outer loop, 3 × vertex, endloop, endfacet …
/// endsolid`). Accepts CRLF, exponents and a missing final newline. Errors are `(line, message)`.
pub(crate) fn parse(bytes: &[u8]) -> Result<Parsed, (usize, String)> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        (
            line_of(bytes, e.valid_up_to()),
            "not UTF-8 text".to_string(),
        )
    })?;
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.split_whitespace().collect::<Vec<_>>()))
        .filter(|(_, t)| !t.is_empty());
    match lines.next() {
        Some((_, t)) if t[0] == "solid" => {}
        Some((n, _)) => return Err((n, "expected `solid`".into())),
        None => return Err((1, "empty file".into())),
    }
    let mut vertices = Vec::new();
    let mut tris = Vec::new();
    let mut last = 1;
    loop {
        let (n, t) = match lines.next() {
            Some(x) => x,
            None => return Err((last, "unexpected end of file, expected `endsolid`".into())),
        };
        last = n;
        match t[0] {
            "endsolid" => break,
            "facet" => {}
            other => {
                return Err((
                    n,
                    format!("expected `facet` or `endsolid`, found `{other}`"),
                ))
            }
        }
        expect(&mut lines, &["outer", "loop"], &mut last)?;
        let base = vertices.len() as u32;
        for _ in 0..3 {
            let (n, t) = expect(&mut lines, &["vertex"], &mut last)?;
            if t.len() != 4 {
                return Err((
                    n,
                    format!("`vertex` needs 3 coordinates, found {}", t.len() - 1),
                ));
            }
            let mut p = [0f32; 3];
            for (c, s) in p.iter_mut().zip(&t[1..]) {
                *c = s
                    .parse()
                    .map_err(|_| (n, format!("`{s}` is not a number")))?;
            }
            vertices.push(Vec3::from(p));
        }
        expect(&mut lines, &["endloop"], &mut last)?;
        expect(&mut lines, &["endfacet"], &mut last)?;
        tris.push([base, base + 1, base + 2]);
    }
    Ok((vertices, tris))
}

fn line_of(bytes: &[u8], offset: usize) -> usize {
    1 + bytes[..offset].iter().filter(|&&b| b == b'\n').count()
}

/// Finds the first line of an OBJ text that `tobj` would reject: a vertex without three numbers,
/// or a face index that is zero, not a number, or beyond the vertices defined so far.
pub(crate) fn locate_obj_error(text: &str) -> Option<(usize, String)> {
    let mut count = 0i64;
    for (i, line) in text.lines().enumerate() {
        let mut t = line.split_whitespace();
        match t.next() {
            Some("v") => {
                let ok = t.take(3).filter(|s| s.parse::<f32>().is_ok()).count() == 3;
                if !ok {
                    return Some((i + 1, format!("vertex needs three numbers: `{line}`")));
                }
                count += 1;
            }
            Some("f") => {
                for v in t {
                    let idx = v.split('/').next().unwrap_or("");
                    match idx.parse::<i64>() {
                        Ok(k) if k > 0 && k <= count => {}
                        Ok(k) if k < 0 && -k <= count => {}
                        Ok(k) => {
                            return Some((
                                i + 1,
                                format!(
                                    "face index {k} out of range (1..={count} vertices so far)"
                                ),
                            ))
                        }
                        Err(_) => {
                            return Some((i + 1, format!("face index `{idx}` is not a number")))
                        }
                    }
                }
            }
            _ => {}
        }
    }
    None
}

/// Takes the next line and checks that it starts with the keywords `what`.
fn expect<'t>(
    lines: &mut impl Iterator<Item = (usize, Vec<&'t str>)>,
    what: &[&str],
    last: &mut usize,
) -> Result<(usize, Vec<&'t str>), (usize, String)> {
    match lines.next() {
        Some((n, t)) if t.len() >= what.len() && t[..what.len()] == *what => {
            *last = n;
            Ok((n, t))
        }
        Some((n, t)) => Err((
            n,
            format!("expected `{}`, found `{}`", what.join(" "), t.join(" ")),
        )),
        None => Err((
            *last,
            format!("unexpected end of file, expected `{}`", what.join(" ")),
        )),
    }
}
