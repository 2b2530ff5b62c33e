//! Reading house texts from a file: one `.json` house, or a ProcTHOR-10K style
//! `.jsonl` (optionally gzip-compressed, detected by its magic bytes) with one
//! house per line. Houses are streamed, so a 600 MB split never sits in memory.

use std::fs::File;
use std::io::{BufRead, BufReader, Read};
use std::path::Path;

use flate2::read::MultiGzDecoder;

use super::error::{FieldError, HouseRef, ImportError};

/// The raw JSON text of one house and its position in the file.
#[derive(Debug, Clone)]
pub struct HouseText {
    /// 0-based line of a `.jsonl(.gz)` (blank lines count), 0 for a `.json`.
    pub index: usize,
    pub text: String,
}

/// Streams the houses of one file.
pub struct HouseReader {
    file: String,
    input: Box<dyn BufRead + Send>,
    one_document: bool,
    next_index: usize,
    done: bool,
}

impl HouseReader {
    /// Open `path`; whether it holds one house or one per line is decided by
    /// its name (`.jsonl` or `.jsonl.gz` means lines).
    pub fn open(path: &Path) -> Result<HouseReader, ImportError> {
        let file = path.display().to_string();
        let fail = |message: String| ImportError::File {
            file: file.clone(),
            message,
        };
        let mut raw = BufReader::new(File::open(path).map_err(|e| fail(format!("cannot open: {e}")))?);
        let gzip = raw
            .fill_buf()
            .map_err(|e| fail(format!("cannot read: {e}")))?
            .starts_with(&[0x1f, 0x8b]);
        let input: Box<dyn BufRead + Send> = if gzip {
            Box::new(BufReader::with_capacity(1 << 16, MultiGzDecoder::new(raw)))
        } else {
            Box::new(raw)
        };
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        let name = name.strip_suffix(".gz").unwrap_or(&name);
        Ok(HouseReader {
            file,
            input,
            one_document: !name.ends_with(".jsonl"),
            next_index: 0,
            done: false,
        })
    }

    /// The file name as it appears in messages.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// Whether the file holds one house (`.json`) rather than one per line.
    pub fn is_single_house(&self) -> bool {
        self.one_document
    }

    fn read_error(&mut self, e: std::io::Error) -> ImportError {
        self.done = true;
        ImportError::File {
            file: self.file.clone(),
            message: format!("read failed after {} lines: {e}", self.next_index),
        }
    }
}

impl Iterator for HouseReader {
    type Item = Result<HouseText, ImportError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        if self.one_document {
            self.done = true;
            let mut bytes = Vec::new();
            if let Err(e) = self.input.read_to_end(&mut bytes) {
                return Some(Err(self.read_error(e)));
            }
            return Some(utf8(&self.file, 0, bytes));
        }
        loop {
            let mut bytes = Vec::new();
            match self.input.read_until(b'\n', &mut bytes) {
                Err(e) => return Some(Err(self.read_error(e))),
                Ok(0) => {
                    self.done = true;
                    return None;
                }
                Ok(_) => {
                    let index = self.next_index;
                    self.next_index += 1;
                    if bytes.iter().all(u8::is_ascii_whitespace) {
                        continue;
                    }
                    while bytes.last().is_some_and(|b| matches!(b, b'\n' | b'\r')) {
                        bytes.pop();
                    }
                    return Some(utf8(&self.file, index, bytes));
                }
            }
        }
    }
}

fn utf8(file: &str, index: usize, bytes: Vec<u8>) -> Result<HouseText, ImportError> {
    String::from_utf8(bytes)
        .map(|text| HouseText { index, text })
        .map_err(|e| {
            ImportError::house(
                file,
                HouseRef { index, id: None },
                FieldError::new("(text)", format!("not UTF-8: {e}")),
            )
        })
}
