//! Where a scene value sits in its file: the line of a place such as `faucets[1]` or `fluid`,
//! so that errors found only when the scene is built can name the line as syntax errors do.

/// The line (1-based) where the scene field `place` (`name` or `name[k]`, a field of the
/// top-level `Scene(...)`) begins in RON `text`, or `None` where it is not written there.
pub fn line_of(text: &str, place: &str) -> Option<usize> {
    let (name, index) = match place.split_once('[') {
        Some((n, rest)) => (n, Some(rest.strip_suffix(']')?.parse::<usize>().ok()?)),
        None => (place, None),
    };
    let b = text.as_bytes();
    let (mut depth, mut line, mut i) = (0i32, 1usize, 0usize);
    // Once the field is found: the list's depth, the items passed and whether the next
    // non-blank character starts one.
    let mut list: Option<(i32, usize, bool)> = None;
    let mut found = false;
    while i < b.len() {
        let c = b[i];
        if c == b'/' && b.get(i + 1) == Some(&b'/') {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
            continue;
        }
        if let Some((d, k, start)) = list.as_mut()
            && !c.is_ascii_whitespace()
            && *start
            && depth == *d
            && c != b']'
        {
            if Some(*k) == index {
                return Some(line);
            }
            *k += 1;
            *start = false;
        }
        match c {
            b'\n' => line += 1,
            b'"' => {
                i += 1;
                while i < b.len() && b[i] != b'"' {
                    if b[i] == b'\\' {
                        i += 1;
                    } else if b[i] == b'\n' {
                        line += 1;
                    }
                    i += 1;
                }
            }
            b'(' | b'[' | b'{' => {
                depth += 1;
                if found && list.is_none() && c == b'[' {
                    list = Some((depth, 0, true));
                }
            }
            b')' | b']' | b'}' => {
                if list.is_some_and(|(d, _, _)| depth == d) {
                    return None;
                }
                depth -= 1;
            }
            b',' => {
                if let Some((d, _, start)) = list.as_mut()
                    && depth == *d
                {
                    *start = true;
                }
            }
            _ if depth == 1 && !found && text[i..].starts_with(name) => {
                let rest = text[i + name.len()..].trim_start();
                let before = i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
                if before && rest.starts_with(':') {
                    if index.is_none() {
                        return Some(line);
                    }
                    found = true;
                    i += name.len();
                    continue;
                }
            }
            _ => {}
        }
        i += 1;
    }
    None
}
