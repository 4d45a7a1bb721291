//! A byte cursor over a BVH text that tracks 1-based line numbers. LF, CRLF and lone CR all end a
//! line, so mixed line endings count correctly. Nothing here allocates.

/// A position in the text and the line it is on.
pub(crate) struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: usize,
}

/// Space, tab, vertical tab, form feed: whitespace inside a line.
fn is_blank(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | 0x0b | 0x0c)
}

fn is_eol(b: u8) -> bool {
    b == b'\n' || b == b'\r'
}

impl<'a> Cursor<'a> {
    pub(crate) fn new(bytes: &'a [u8]) -> Self {
        Cursor { bytes, pos: 0, line: 1 }
    }

    /// The current 1-based line.
    pub(crate) fn line(&self) -> usize {
        self.line
    }

    /// Bytes not read yet.
    pub(crate) fn remaining(&self) -> usize {
        self.bytes.len() - self.pos
    }

    /// Consumes one line ending at `pos` (CRLF counts as one).
    fn eat_eol(&mut self) {
        if self.bytes[self.pos] == b'\r' && self.bytes.get(self.pos + 1) == Some(&b'\n') {
            self.pos += 1;
        }
        self.pos += 1;
        self.line += 1;
    }

    /// Skips whitespace, line endings included.
    fn skip_space(&mut self) {
        while let Some(&b) = self.bytes.get(self.pos) {
            if is_eol(b) {
                self.eat_eol();
            } else if is_blank(b) {
                self.pos += 1;
            } else {
                break;
            }
        }
    }

    /// The next whitespace-separated token and its line, or `None` at the end of the text.
    pub(crate) fn token(&mut self) -> Option<(&'a [u8], usize)> {
        self.skip_space();
        let start = self.pos;
        while self.pos < self.bytes.len() && !self.bytes[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        (self.pos > start).then(|| (&self.bytes[start..self.pos], self.line))
    }

    /// The rest of the current line with surrounding whitespace trimmed (may be empty), and its line.
    /// The line ending is consumed.
    pub(crate) fn rest_of_line(&mut self) -> (&'a [u8], usize) {
        let line = self.line;
        let start = self.pos;
        while self.pos < self.bytes.len() && !is_eol(self.bytes[self.pos]) {
            self.pos += 1;
        }
        let text = self.bytes[start..self.pos].trim_ascii();
        if self.pos < self.bytes.len() {
            self.eat_eol();
        }
        (text, line)
    }

    /// The next line (without its ending) and its number, or `None` at the end of the text.
    pub(crate) fn next_line(&mut self) -> Option<(&'a [u8], usize)> {
        (self.pos < self.bytes.len()).then(|| self.rest_of_line())
    }

    /// Skips whitespace and reports whether the text is used up.
    pub(crate) fn at_end(&mut self) -> bool {
        self.skip_space();
        self.pos >= self.bytes.len()
    }
}

/// The whitespace-separated fields of one line.
pub(crate) fn fields(line: &[u8]) -> impl Iterator<Item = &[u8]> {
    line.split(|b| b.is_ascii_whitespace()).filter(|f| !f.is_empty())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_lines_across_mixed_endings() {
        let mut c = Cursor::new(b"A\r\nB\nC\rD  \r\n\r\nE");
        let got: Vec<_> = std::iter::from_fn(|| c.token()).collect();
        let want: Vec<(&[u8], usize)> = vec![(b"A", 1), (b"B", 2), (b"C", 3), (b"D", 4), (b"E", 6)];
        assert_eq!(got, want);
        assert!(c.at_end());
    }

    #[test]
    fn rest_of_line_trims_and_consumes_the_ending() {
        let mut c = Cursor::new(b"JOINT mixamorig:Left Arm \t\r\n{");
        assert_eq!(c.token(), Some((&b"JOINT"[..], 1)));
        assert_eq!(c.rest_of_line(), (&b"mixamorig:Left Arm"[..], 1));
        assert_eq!(c.token(), Some((&b"{"[..], 2)));
        assert_eq!(c.next_line(), None);
        let mut c = Cursor::new(b"a\n\r\nb");
        assert_eq!(c.next_line(), Some((&b"a"[..], 1)));
        assert_eq!(c.next_line(), Some((&b""[..], 2)));
        assert_eq!(c.next_line(), Some((&b"b"[..], 3)));
    }

    #[test]
    fn fields_split_on_tabs_and_spaces() {
        let got: Vec<_> = fields(b" 1.0\t-0  2.3e-05 ").collect();
        assert_eq!(got, vec![&b"1.0"[..], b"-0", b"2.3e-05"]);
    }
}
