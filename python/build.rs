//! The commit the extension is built from: the same build script as `kt`'s.

include!("../build.rs");
