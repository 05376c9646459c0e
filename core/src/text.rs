//! Plain-text tables for the terminal: every column as wide as its widest cell (a long
//! variant label widens its column instead of pushing the row out of line).

/// Column alignment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Align {
    Left,
    Right,
}

/// A table with a header row, columns padded to their widest cell and separated by two
/// spaces; trailing spaces trimmed.
///
/// ```
/// use consensus_mc_core::text::{Align, table};
/// let t = table(
///     &[("variant", Align::Left), ("runs", Align::Right)],
///     &[vec!["a_very_long_variant_label".into(), "12".into()], vec!["b".into(), "3".into()]],
/// );
/// let lines: Vec<&str> = t.lines().collect();
/// assert_eq!(lines[1].len(), lines[2].len());
/// assert!(lines[2].ends_with(" 3"));
/// ```
pub fn table(header: &[(&str, Align)], rows: &[Vec<String>]) -> String {
    let w: Vec<usize> = header
        .iter()
        .enumerate()
        .map(|(i, (h, _))| {
            rows.iter()
                .filter_map(|r| r.get(i))
                .map(|c| c.chars().count())
                .chain([h.chars().count()])
                .max()
                .unwrap_or(0)
        })
        .collect();
    let line = |cells: &mut dyn Iterator<Item = &str>| {
        let mut s = String::new();
        for (i, c) in cells.enumerate() {
            if i > 0 {
                s.push_str("  ");
            }
            let pad = w[i].saturating_sub(c.chars().count());
            match header[i].1 {
                Align::Left => {
                    s.push_str(c);
                    s.push_str(&" ".repeat(pad));
                }
                Align::Right => {
                    s.push_str(&" ".repeat(pad));
                    s.push_str(c);
                }
            }
        }
        s.trim_end().to_string() + "\n"
    };
    let mut out = line(&mut header.iter().map(|(h, _)| *h));
    for r in rows {
        out += &line(&mut r.iter().map(|c| c.as_str()));
    }
    out
}
