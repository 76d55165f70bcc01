//! Consistent Overhead Byte Stuffing (Cheshire & Baker, 1999).
//!
//! The encoded form contains no `0x00`; the caller appends the `0x00` delimiter. Overhead is at
//! most one byte per 254 bytes of input plus one.

/// Maximum encoded length of `n` input bytes (without the delimiter).
pub const fn max_encoded_len(n: usize) -> usize {
    n + n / 254 + 1
}

/// Error from [`decode_in_place`] / [`encode`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CobsError {
    /// The output buffer is too small.
    BufferTooSmall,
    /// A code byte points past the end of the input, or a `0x00` occurs inside the data.
    Malformed,
}

/// Encode `src` into `dst`, returning the number of bytes written (no delimiter).
pub fn encode(src: &[u8], dst: &mut [u8]) -> Result<usize, CobsError> {
    if dst.len() < max_encoded_len(src.len()) {
        return Err(CobsError::BufferTooSmall);
    }
    let mut code_pos = 0;
    let mut out = 1;
    let mut code: u8 = 1;
    for (i, &b) in src.iter().enumerate() {
        if b == 0 {
            dst[code_pos] = code;
            code_pos = out;
            out += 1;
            code = 1;
        } else {
            dst[out] = b;
            out += 1;
            code += 1;
            // A full block ends without an implied zero; open the next one only if input remains.
            if code == 0xFF && i + 1 < src.len() {
                dst[code_pos] = code;
                code_pos = out;
                out += 1;
                code = 1;
            }
        }
    }
    dst[code_pos] = code;
    Ok(out)
}

/// Decode a COBS block (without its delimiter) in place; returns the decoded length.
pub fn decode_in_place(buf: &mut [u8]) -> Result<usize, CobsError> {
    let n = buf.len();
    let mut read = 0;
    let mut write = 0;
    while read < n {
        let code = buf[read] as usize;
        if code == 0 {
            return Err(CobsError::Malformed);
        }
        read += 1;
        let end = read + code - 1;
        if end > n {
            return Err(CobsError::Malformed);
        }
        while read < end {
            let b = buf[read];
            if b == 0 {
                return Err(CobsError::Malformed);
            }
            buf[write] = b;
            write += 1;
            read += 1;
        }
        // A code below 0xFF means a zero followed, except at the very end of the block.
        if code < 0xFF && read < n {
            buf[write] = 0;
            write += 1;
        }
    }
    Ok(write)
}
