use iceoryx2::prelude::ZeroCopySend;

/// A short fixed-capacity UTF-8 text (reasons, errors) that fits in shared memory.
#[repr(C)]
#[derive(Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("rpo::FixedText.v1")]
pub struct FixedText {
    len: u32,
    bytes: [u8; 252],
}

impl Default for FixedText {
    fn default() -> Self {
        FixedText {
            len: 0,
            bytes: [0; 252],
        }
    }
}

impl FixedText {
    /// Copies `s`, truncated at a character boundary to the capacity.
    pub fn new(s: &str) -> Self {
        let mut t = FixedText::default();
        let mut end = s.len().min(t.bytes.len());
        while !s.is_char_boundary(end) {
            end -= 1;
        }
        t.bytes[..end].copy_from_slice(&s.as_bytes()[..end]);
        t.len = end as u32;
        t
    }

    /// The text (empty if the bytes are not valid UTF-8).
    pub fn as_str(&self) -> &str {
        let len = (self.len as usize).min(self.bytes.len());
        std::str::from_utf8(&self.bytes[..len]).unwrap_or("")
    }
}

impl std::fmt::Debug for FixedText {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:?}", self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truncates_on_char_boundary() {
        let long = "é".repeat(200);
        let t = FixedText::new(&long);
        assert!(t.as_str().len() <= 252);
        assert!(t.as_str().chars().all(|c| c == 'é'));
        assert_eq!(FixedText::new("ik failed").as_str(), "ik failed");
    }
}
