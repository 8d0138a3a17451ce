//! Bounded reads of the text files a user names (URDFs, scenario files and their includes, object
//! files, sweep files, `coop inspect` arguments): [`read_text`] is the one function every loader
//! reads them with, so that `/dev/zero`, a FIFO, a directory or a multi-GB file is refused with an
//! error naming the file instead of being read until memory runs out (docs/reliability.md).

use std::io::{self, Read};
use std::path::Path;

/// The largest input text file read, in bytes (64 MiB). The largest shipped URDF is far below 1 MiB;
/// a file beyond this is a mistake (a log, an archive) rather than a robot description.
pub const MAX_INPUT_BYTES: u64 = 64 * 1024 * 1024;

/// What a path that is not a regular file is, for the message.
fn kind_of(meta: &std::fs::Metadata) -> &'static str {
    let t = meta.file_type();
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_dir() {
        "a directory"
    } else {
        "not a regular file"
    }
}

/// Reads the UTF-8 text file at `path`, refusing (with an [`io::Error`] whose message says why,
/// e.g. "a character device, not a regular file"; every caller's error names the path) anything that is not a regular file — checked before the file is
/// opened, so a FIFO cannot block — and any file larger than [`MAX_INPUT_BYTES`]. At most
/// `MAX_INPUT_BYTES + 1` bytes are ever read, even from a file that grows while it is read.
pub fn read_text(path: impl AsRef<Path>) -> io::Result<String> {
    let path = path.as_ref();
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{}, not a regular file", kind_of(&meta)),
        ));
    }
    let too_big = |n: u64| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!(
                "{n} bytes, more than the {} MiB limit for input files",
                MAX_INPUT_BYTES / (1024 * 1024)
            ),
        )
    };
    if meta.len() > MAX_INPUT_BYTES {
        return Err(too_big(meta.len()));
    }
    let mut text = String::with_capacity(meta.len() as usize);
    std::fs::File::open(path)?
        .take(MAX_INPUT_BYTES + 1)
        .read_to_string(&mut text)?;
    if text.len() as u64 > MAX_INPUT_BYTES {
        return Err(too_big(text.len() as u64));
    }
    Ok(text)
}
