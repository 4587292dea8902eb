//! Damaged and mismatched demo files: a flipped bit is refused, never trained on; a demo of
//! another task or split is refused; one bad file can be skipped without losing the others.

mod common;
use common::Scratch;

use harness::demo::{
    parse_episode, read_episode, record_episode, write_mcap, DemoConfig, Episode, Expected, SampleStream, Split,
};
use harness::render::Renderer;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn scratch(name: &str) -> Scratch {
    Scratch::new(&format!("kt-bad-demos-{name}"))
}

/// One recorded push_buttons demo (train split), written once per test process.
fn recorded() -> &'static (PathBuf, Vec<u8>) {
    static FILE: OnceLock<(PathBuf, Vec<u8>)> = OnceLock::new();
    FILE.get_or_init(|| {
        let mut r = Renderer::new(64, 64, 4).expect("a wgpu adapter (mesa-vulkan-drivers)");
        let task = tasks::by_name("push_buttons").unwrap();
        let ep =
            record_episode(task, 3, 0, Split::Train, &DemoConfig { image_size: 64, dense_every: 4 }, &mut r).unwrap();
        assert!(ep.success, "{:?}", ep.failure);
        let path = scratch("recorded").keep().join("train_0000_v0_seed_3.mcap");
        write_mcap(&ep, "test", &path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        (path, bytes)
    })
}

fn same_data(a: &Episode, b: &Episode) -> bool {
    a.metadata == b.metadata && a.frames == b.frames && a.actions == b.actions
}

#[test]
fn every_flipped_bit_in_a_chunk_is_refused() {
    let (path, bytes) = recorded();
    let original = read_episode(path).unwrap();
    let summary = mcap::Summary::read(bytes).unwrap().expect("a summary section");
    assert!(!summary.chunk_indexes.is_empty());
    let mut flips = 0;
    for chunk in &summary.chunk_indexes {
        // The compressed records are the last `compressed_size` bytes of the chunk record.
        let end = (chunk.chunk_start_offset + chunk.chunk_length) as usize;
        let start = end - chunk.compressed_size as usize;
        for k in 0..8 {
            let at = start + (end - start - 1) * k / 7;
            let mut damaged = bytes.clone();
            damaged[at] ^= 1 << (k % 8);
            let e = parse_episode(path, &damaged).err().unwrap_or_else(|| panic!("a flip at byte {at} was accepted"));
            assert!(e.to_string().contains(&path.display().to_string()), "{e}");
            flips += 1;
        }
    }
    assert!(flips >= 8);
    // Anywhere in the file: refused, or (in bytes the reader does not use, such as the summary's
    // indexes) read back as exactly the original data. Never different data.
    let mut refused = 0;
    for k in 0..200 {
        let at = (bytes.len() - 1) * k / 199;
        let mut damaged = bytes.clone();
        damaged[at] ^= 0x04;
        match parse_episode(path, &damaged) {
            Err(_) => refused += 1,
            Ok(ep) => assert!(same_data(&ep, &original), "a flip at byte {at} of {} changed the data", bytes.len()),
        }
    }
    assert!(refused > 150, "only {refused} of 200 flips refused");
}

#[test]
fn truncated_and_padded_files_are_refused() {
    let (path, bytes) = recorded();
    for cut in [0, 1, 8, 100, bytes.len() / 3, bytes.len() / 2, bytes.len() - 9, bytes.len() - 1] {
        assert!(parse_episode(path, &bytes[..cut]).is_err(), "cut at {cut} accepted");
    }
    let mut padded = bytes.clone();
    padded.extend_from_slice(b"trailing garbage");
    assert!(parse_episode(path, &padded).is_err());
    // Even a whole second file after the first one's end magic.
    let mut doubled = bytes.clone();
    doubled.extend_from_slice(bytes);
    assert!(parse_episode(path, &doubled).is_err(), "bytes after the end magic were accepted");
    let e = read_episode(Path::new("/dev/zero")).unwrap_err().to_string();
    assert!(e.contains("/dev/zero") && e.contains("limit"), "{e}");
}

#[test]
fn a_demo_of_another_task_or_split_is_refused() {
    let (path, _) = recorded();
    let ep = read_episode(path).unwrap();
    let expect = |task: &str, split: Split| Expected { task: Some(task.into()), split: Some(split) };
    expect("push_buttons", Split::Train).check(&ep).unwrap();
    let e = expect("open_drawer", Split::Train).check(&ep).unwrap_err().to_string();
    assert!(e.contains("recorded for task push_buttons, not open_drawer") && e.contains("seed_3.mcap"), "{e}");
    let e = expect("push_buttons", Split::Test).check(&ep).unwrap_err().to_string();
    assert!(e.contains("from the train split, not the test split"), "{e}");
}

#[test]
fn the_sample_stream_reports_a_bad_file_and_goes_on() {
    let (path, bytes) = recorded();
    let dir = scratch("stream");
    std::fs::copy(path, dir.join("a.mcap")).unwrap();
    std::fs::write(dir.join("b.mcap"), &bytes[..bytes.len() / 2]).unwrap();
    std::fs::copy(path, dir.join("c.mcap")).unwrap();
    let per_file = read_episode(path).unwrap().samples().len();
    assert!(per_file > 0);
    let expected = Expected { task: Some("push_buttons".into()), split: Some(Split::Train) };
    let items: Vec<_> = SampleStream::open_expecting(&dir, expected).unwrap().collect();
    let errors: Vec<String> = items.iter().filter_map(|r| r.as_ref().err().map(|e| e.to_string())).collect();
    assert_eq!(errors.len(), 1, "{errors:?}");
    assert!(errors[0].contains("b.mcap"), "{errors:?}");
    assert_eq!(items.iter().filter(|r| r.is_ok()).count(), 2 * per_file);
    // The error comes in file order, after a.mcap's samples.
    assert!(items[..per_file].iter().all(|r| r.is_ok()) && items[per_file].is_err());
    // Another task's expectation refuses every file.
    let wrong = Expected { task: Some("open_drawer".into()), split: None };
    assert!(SampleStream::open_expecting(&dir, wrong).unwrap().all(|r| r.is_err()));
}

fn kt(args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_kt"))
        .args(args)
        .env("XDG_RUNTIME_DIR", "/tmp")
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

#[test]
fn kt_train_stops_at_a_bad_demo_unless_told_to_skip_it() {
    let (path, bytes) = recorded();
    let dir = scratch("train");
    let demos = dir.join("demos");
    std::fs::create_dir_all(&demos).unwrap();
    std::fs::copy(path, demos.join("a.mcap")).unwrap();
    let mut flipped = bytes.clone();
    let n = flipped.len();
    flipped[n / 2] ^= 0x01;
    std::fs::write(demos.join("b.mcap"), &flipped).unwrap();
    let out = dir.join("ckpt");
    let d = demos.to_str().unwrap();
    let o = out.to_str().unwrap();
    let (code, _, err) = kt(&["train", "--task", "push_buttons", "--demos", d, "--steps", "1", "--out", o]);
    assert_ne!(code, 0);
    assert!(err.contains("b.mcap") && err.contains("--skip-bad"), "{err}");
    assert!(!out.exists(), "a checkpoint was written");
    let (code, stdout, err) =
        kt(&["train", "--task", "push_buttons", "--demos", d, "--steps", "1", "--out", o, "--skip-bad"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("skipped:") && err.contains("b.mcap"), "{err}");
    assert!(stdout.contains("1 bad files skipped"), "{stdout}");
    // With every file bad, each skipped file's reason still comes before the refusal.
    let only_bad = dir.join("only_bad");
    std::fs::create_dir_all(&only_bad).unwrap();
    std::fs::write(only_bad.join("b.mcap"), &flipped).unwrap();
    let none = dir.join("none");
    let (code, _, err) = kt(&[
        "train",
        "--task",
        "push_buttons",
        "--demos",
        only_bad.to_str().unwrap(),
        "--steps",
        "1",
        "--out",
        none.to_str().unwrap(),
        "--skip-bad",
    ]);
    assert_ne!(code, 0);
    let (skip, refusal) = (err.find("skipped:"), err.find("no train samples"));
    assert!(skip.is_some() && refusal.is_some() && skip < refusal && err.contains("b.mcap"), "{err}");
    assert!(!none.exists(), "a checkpoint was written");
    // The checkpoint remembers its task: evaluating it on another task is refused.
    let (code, _, err) =
        kt(&["eval", "--task", "open_drawer", "--policy", &format!("transporter:{o}"), "--episodes", "1"]);
    assert_ne!(code, 0);
    assert!(err.contains("trained for task push_buttons, not open_drawer"), "{err}");
    // A demo of another task is refused by name.
    let (code, _, err) = kt(&["train", "--task", "open_drawer", "--demos", d, "--steps", "1", "--out", o]);
    assert_ne!(code, 0);
    assert!(err.contains("recorded for task push_buttons, not open_drawer"), "{err}");
}

#[test]
fn a_flipped_bit_in_the_episode_metadata_is_refused() {
    // The metadata record sits outside the chunks, covered by the data section's CRC.
    let (path, bytes) = recorded();
    let at = bytes.windows(12).rposition(|w| w == b"push_buttons").expect("the task name in the metadata");
    let mut damaged = bytes.clone();
    damaged[at] ^= 0x01; // "push_buttons" -> "qush_buttons"
    let e = parse_episode(path, &damaged).err().expect("a changed task name was accepted").to_string();
    assert!(e.contains("seed_3.mcap"), "{e}");
}

/// An uncompressed one-message MCAP whose message record inside the chunk claims `length`
/// bytes, with the chunk CRC recomputed so only the length check can catch it.
fn claiming(length: u64) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    {
        let mut w = mcap::WriteOptions::new().compression(None).create(&mut out).unwrap();
        let channel = w.add_channel(0, harness::demo::TOPIC_STATE, "json", &Default::default()).unwrap();
        let header = mcap::records::MessageHeader { channel_id: channel, sequence: 0, log_time: 1, publish_time: 1 };
        w.write_to_known_channel(&header, b"MARKERMARKERMARK").unwrap();
        let metadata = [("task".to_string(), "push_buttons".to_string())].into_iter().collect();
        w.write_metadata(&mcap::records::Metadata { name: "episode".into(), metadata }).unwrap();
        w.finish().unwrap();
    }
    let mut b = out.into_inner();
    // Top-level records: opcode (1 byte), length (8 bytes), body. Chunk bodies: start and end
    // time, uncompressed size, CRC, compression string, compressed size, records.
    let mut i = 8;
    while b[i] != 0x06 {
        i += 9 + u64::from_le_bytes(b[i + 1..i + 9].try_into().unwrap()) as usize;
    }
    let body = i + 9;
    let compression_len = u32::from_le_bytes(b[body + 28..body + 32].try_into().unwrap()) as usize;
    let records = body + 32 + compression_len + 8;
    let records_len = u64::from_le_bytes(b[records - 8..records].try_into().unwrap()) as usize;
    let marker = b.windows(16).position(|w| w == b"MARKERMARKERMARK").unwrap();
    let message = (records..marker).rev().find(|&k| b[k] == 0x05).unwrap();
    b[message + 1..message + 9].copy_from_slice(&length.to_le_bytes());
    let crc = crc32fast::hash(&b[records..records + records_len]);
    b[body + 24..body + 28].copy_from_slice(&crc.to_le_bytes());
    // DataEnd's CRC set to 0, "not computed", so the data section check does not stop it first.
    let data_end = b.windows(9).position(|w| w[0] == 0x0f && w[1..] == 4u64.to_le_bytes()).unwrap();
    b[data_end + 9..data_end + 13].copy_from_slice(&[0; 4]);
    b
}

#[test]
fn a_record_length_beyond_its_chunk_is_refused_not_allocated() {
    // Found by fuzzing: mcap's own message stream allocated whatever such a length claimed and
    // aborted the process ("memory allocation of 75866302320717 bytes failed").
    let path = Path::new("claims.mcap");
    for length in [1u64 << 46, u64::MAX / 2, 1 << 20] {
        let e = parse_episode(path, &claiming(length)).err().expect("accepted").to_string();
        assert!(e.contains("claims.mcap") && !e.contains("/robot/state"), "{e}");
    }
    // With its true length (channel, sequence, two times, 16 bytes) the message is read, and
    // only then refused, as the JSON it is not.
    let e = parse_episode(path, &claiming(2 + 4 + 8 + 8 + 16)).err().unwrap().to_string();
    assert!(e.contains("/robot/state"), "{e}");
}
