//! What the commands print, one module per subject: a `#[derive(Serialize)]` view for
//! `--json` (and the JSON files `trot` writes), built from the coordinator's messages or the
//! worker's types, and the text people read. Scripts read the JSON, so each field is defined
//! once, here, and tests/golden.rs holds the output byte for byte.

pub mod bench;
pub mod data;
pub mod eval;
pub mod robot;
pub mod run;
pub mod study;
pub mod trial;
pub mod worker;

use serde::Serialize;

/// The order of the keys of a JSON object.
#[derive(Debug, Clone, Copy)]
pub enum KeyOrder {
    /// Sorted by name at every depth, nested types included: how every `--json` but bench's
    /// has always printed (it was built as a `serde_json::Value`, whose objects are sorted).
    Sorted,
    /// The view's field order: how `trot bench sim --json` has always printed.
    Declared,
}

/// `view` as pretty-printed JSON, with a final newline.
pub fn to_json<T: Serialize>(view: &T, order: KeyOrder) -> serde_json::Result<String> {
    let text = match order {
        KeyOrder::Sorted => {
            let mut value = serde_json::to_value(view)?;
            value.sort_all_objects();
            serde_json::to_string_pretty(&value)?
        }
        KeyOrder::Declared => serde_json::to_string_pretty(view)?,
    };
    Ok(text + "\n")
}
