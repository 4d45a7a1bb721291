//! Bytes to text: UTF-8 (with or without BOM), UTF-16 LE/BE with BOM (as Praat writes non-ASCII
//! TextGrids), and Latin-1 as a last resort for old 8-bit files (with a warning).

use crate::ParseError;

/// Decodes a transcript file's bytes. CRLF and CR line ends are left to the line-based readers, which
/// all split with [`lines`].
pub fn decode(bytes: &[u8]) -> Result<String, ParseError> {
    if let Some(rest) = bytes.strip_prefix(&[0xEF, 0xBB, 0xBF]) {
        return utf8(rest);
    }
    if let Some(rest) = bytes.strip_prefix(&[0xFF, 0xFE]) {
        return utf16(rest, u16::from_le_bytes);
    }
    if let Some(rest) = bytes.strip_prefix(&[0xFE, 0xFF]) {
        return utf16(rest, u16::from_be_bytes);
    }
    match std::str::from_utf8(bytes) {
        Ok(s) => Ok(s.to_string()),
        Err(e) => {
            let line = 1 + bytes[..e.valid_up_to()].iter().filter(|&&b| b == b'\n').count();
            tracing::warn!("line {line}: not UTF-8 (and no BOM); reading the file as Latin-1");
            Ok(bytes.iter().map(|&b| b as char).collect())
        }
    }
}

fn utf8(bytes: &[u8]) -> Result<String, ParseError> {
    std::str::from_utf8(bytes).map(str::to_string).map_err(|e| {
        let line = 1 + bytes[..e.valid_up_to()].iter().filter(|&&b| b == b'\n').count();
        ParseError::new(line, "invalid UTF-8 after a UTF-8 byte-order mark")
    })
}

fn utf16(bytes: &[u8], unit: fn([u8; 2]) -> u16) -> Result<String, ParseError> {
    if !bytes.len().is_multiple_of(2) {
        return Err(ParseError::new(0, "UTF-16 file with an odd number of bytes"));
    }
    let units = bytes.chunks_exact(2).map(|c| unit([c[0], c[1]]));
    char::decode_utf16(units).collect::<Result<String, _>>().map_err(|e| {
        ParseError::new(0, format!("invalid UTF-16: unpaired surrogate {:#x}", e.unpaired_surrogate()))
    })
}

/// Lines with their 1-based numbers, without `\n`, `\r\n` or a lone `\r` line end.
pub fn lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.split('\n').enumerate().map(|(i, l)| (i + 1, l.strip_suffix('\r').unwrap_or(l)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utf16_with_bom_in_both_byte_orders() {
        let text = "xmin = 0\n\"naïve\"";
        let le: Vec<u8> =
            [0xFF, 0xFE].into_iter().chain(text.encode_utf16().flat_map(u16::to_le_bytes)).collect();
        let be: Vec<u8> =
            [0xFE, 0xFF].into_iter().chain(text.encode_utf16().flat_map(u16::to_be_bytes)).collect();
        assert_eq!(decode(&le).unwrap(), text);
        assert_eq!(decode(&be).unwrap(), text);
        assert!(decode(&le[..le.len() - 1]).is_err());
    }

    #[test]
    fn utf8_bom_is_dropped_and_latin1_is_a_fallback() {
        assert_eq!(decode(b"\xEF\xBB\xBFab").unwrap(), "ab");
        assert_eq!(decode(b"caf\xE9").unwrap(), "café");
    }

    #[test]
    fn crlf_lines() {
        let got: Vec<_> = lines("a\r\nb\nc").collect();
        assert_eq!(got, [(1, "a"), (2, "b"), (3, "c")]);
    }
}
