//! Arbitrary bytes (and mutated real key-frame files, `fuzz/corpus/keyfile`)
//! into the key-frame reader, then recovery as `mokey recover` runs it:
//! nothing may panic, hang or allocate beyond a fixed multiple of the input
//! (run with `-malloc_limit_mb`), and a file that reads writes back to the
//! same file.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mokey_core::keyfile::KeyFile;

/// Recovery's own output is frames × nodes positions, which a small file
/// may rightly ask for (two key frames can span a long take); `mokey
/// recover` checks it against `--max-memory` first. Here it is run when it
/// is small, so that each input stays quick.
const RECOVER_UP_TO: u64 = 4 << 20;

fuzz_target!(|data: &[u8]| {
    let Ok(file) = KeyFile::from_bytes(data) else {
        return;
    };
    if file.recovery_bytes() <= RECOVER_UP_TO {
        let all = file.recover();
        let shown = file.recover_as_source();
        assert_eq!(all.len(), shown.len());
        assert_eq!(all.len(), file.frames * file.rig.node_count());
    }
    let again = KeyFile::from_bytes(&file.to_bytes()).expect("what was written reads");
    // NaN values (which the file may hold) are not equal to themselves:
    // compare the bytes written instead.
    assert_eq!(again.to_bytes(), file.to_bytes());
});
