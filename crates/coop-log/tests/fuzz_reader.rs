//! Fuzzing the MCAP reader that `coop plot` and `coop export` use, and `recover`
//! (docs/reliability.md, "Fuzzing"): byte-level mutations of a valid run log (bytes changed,
//! record lengths and sizes overwritten with extreme values, the file cut or a range repeated)
//! must read or fail with an error — never panic — and every channel of a file that opens must
//! give its messages or an error.
//!
//! `cargo test -p coop-log --test integration fuzz_reader::` runs 128 cases;
//! `COOP_FUZZ_CASES=1000000 cargo test --release --workspace --test integration fuzz_reader::`
//! runs a million. A failing case is shrunk and kept by
//! proptest in tests/fuzz_reader.proptest-regressions (committed).

use coop_log::{LoggerOptions, RunLog};
use coop_testkit::fuzz;
use proptest::prelude::*;

use crate::common;

/// A valid log of 10 steps in small (1 KiB) chunks — several chunks, message indexes, an
/// attachment, metadata and the summary section, small enough for a million cases in an hour.
fn valid() -> &'static [u8] {
    static LOG: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    LOG.get_or_init(|| {
        let p = fuzz::scratch_dir("reader").join("valid.mcap");
        let options = LoggerOptions {
            chunk_size: 1024,
            ..LoggerOptions::default()
        };
        let mut log = RunLog::create_with(&p, &common::two_arm_layout(), &options).unwrap();
        let urdf =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/two_link.urdf");
        log.attach_urdf("left.urdf", &urdf).unwrap();
        let mut poses = Vec::new();
        for k in 0..10 {
            common::log_step(&mut log, k, &mut poses);
        }
        log.summary(&serde_json::json!({"ok": true})).unwrap();
        drop(log);
        std::fs::read(&p).unwrap()
    })
}

#[derive(Debug, Clone)]
enum Edit {
    Byte(usize, u8),
    /// Eight bytes at a position overwritten (a record length, a chunk's sizes, an offset).
    Word(usize, u64),
    Truncate(usize),
    Repeat(usize, usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    let words = prop::sample::select(vec![
        0u64,
        1,
        u64::MAX,
        u64::MAX / 2,
        1 << 32,
        1 << 40,
        0xFFFF_FFFF,
        7,
    ]);
    prop_oneof![
        3 => (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Byte(i, b)),
        3 => (any::<usize>(), words).prop_map(|(i, w)| Edit::Word(i, w)),
        1 => any::<usize>().prop_map(Edit::Truncate),
        1 => (any::<usize>(), 1usize..4096).prop_map(|(i, n)| Edit::Repeat(i, n)),
    ]
}

fn apply(data: &[u8], edits: &[Edit]) -> Vec<u8> {
    let mut d = data.to_vec();
    for e in edits {
        let n = d.len().max(1);
        match *e {
            Edit::Byte(i, b) => {
                if !d.is_empty() {
                    d[i % n] = b;
                }
            }
            Edit::Word(i, w) => {
                if d.len() >= 8 {
                    let at = i % (d.len() - 7);
                    d[at..at + 8].copy_from_slice(&w.to_le_bytes());
                }
            }
            Edit::Truncate(i) => d.truncate(i % n),
            Edit::Repeat(i, len) => {
                let at = i % n;
                let end = (at + len).min(d.len());
                let piece = d[at..end].to_vec();
                d.splice(at..at, piece);
            }
        }
    }
    d
}

proptest! {
    #![proptest_config(ProptestConfig { cases: fuzz::cases(128), ..ProptestConfig::default() })]

    #[test]
    fn mutated_logs_read_or_fail_cleanly(edits in prop::collection::vec(edit(), 1..4)) {
        let d = fuzz::scratch_dir("reader");
        let p = d.join("mutant.mcap");
        std::fs::write(&p, apply(valid(), &edits)).unwrap();
        if let Ok(log) = coop_log::read(&p) {
            let topics: Vec<&str> = log.channels().iter().map(|c| c.topic.as_str()).collect();
            let _ = log.messages_of(&topics);
            if let Some(t) = topics.first() {
                let _ = log.messages(t);
            }
        }
        let _ = coop_log::recover(&p, d.join("recovered.mcap"));
    }
}

/// The valid log itself reads, and most single-byte mutants still open (the mutations exercise
/// the reading paths, not only the magic check).
#[test]
fn the_base_log_reads() {
    let d = fuzz::scratch_dir("reader");
    let p = d.join("base.mcap");
    std::fs::write(&p, valid()).unwrap();
    let log = coop_log::read(&p).unwrap();
    assert!(log.is_complete());
    let mut opened = 0;
    for i in 0..50usize {
        std::fs::write(&p, apply(valid(), &[Edit::Byte(i * 211 + 64, 0x5a)])).unwrap();
        opened += usize::from(coop_log::read(&p).is_ok());
    }
    assert!(opened > 10, "{opened} of 50 single-byte mutants opened");
}

/// The crash the fuzzer found, kept as a regression case: a length field anywhere in the file —
/// a record's, or one inside a chunk — overwritten with a huge value made the mcap crate allocate
/// that much and abort. Every 8-byte position of an uncompressed log (so that the records inside
/// its chunks are addressable) is overwritten in turn: each must read or fail with an error.
#[test]
fn a_huge_length_anywhere_is_an_error_not_an_abort() {
    let d = fuzz::scratch_dir("reader");
    let p = d.join("plain.mcap");
    let options = LoggerOptions {
        chunk_size: 2 * 1024,
        compression: coop_log::Compression::None,
        ..LoggerOptions::default()
    };
    let mut log = RunLog::create_with(&p, &common::two_arm_layout(), &options).unwrap();
    let mut poses = Vec::new();
    common::log_step(&mut log, 0, &mut poses);
    drop(log);
    let valid = std::fs::read(&p).unwrap();
    let m = d.join("plain_mutant.mcap");
    let mut refused = 0;
    for at in 0..valid.len() - 8 {
        let mut bad = valid.clone();
        bad[at..at + 8].copy_from_slice(&0x2222_2222_2222_2222u64.to_le_bytes());
        // In memory (the reader is the same as for a file): ~40 000 mutants without writing each.
        if at % 16 == 0 {
            std::fs::write(&m, &bad).unwrap();
            let _ = coop_log::recover(&m, d.join("plain_recovered.mcap"));
        }
        match coop_log::LogFile::from_bytes(bad, &m) {
            Ok(log) => {
                let topics: Vec<&str> = log.channels().iter().map(|c| c.topic.as_str()).collect();
                let _ = log.messages_of(&topics);
            }
            Err(_) => refused += 1,
        }
    }
    assert!(refused > 0);
}

/// The second crash the fuzzer found, kept as a regression case: a summary's attachment index
/// whose offset + length overflows u64 made mcap 0.26's `read::attachment` panic (an overflow in
/// debug builds, an out-of-range slice in release). It is an error naming the attachment now.
#[test]
fn an_attachment_index_past_the_end_is_an_error_not_a_panic() {
    let data = valid();
    let summary = mcap::Summary::read(data).unwrap().unwrap();
    let index = &summary.attachment_indexes[0];
    // The AttachmentIndex record: opcode 0x0A, an 8-byte record length, then its offset field.
    let at = (0..data.len() - 17)
        .find(|&p| data[p] == 0x0A && data[p + 9..p + 17] == index.offset.to_le_bytes())
        .expect("the attachment index record");
    let d = fuzz::scratch_dir("reader");
    for offset in [u64::MAX - 100, u64::MAX, data.len() as u64] {
        let mut bad = data.to_vec();
        bad[at + 9..at + 17].copy_from_slice(&offset.to_le_bytes());
        let p = d.join("bad_index.mcap");
        std::fs::write(&p, &bad).unwrap();
        let e = match coop_log::read(&p) {
            Ok(_) => panic!("offset {offset}: read, not refused"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains("attachment left.urdf"), "{e}");
    }
}
