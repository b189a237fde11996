//! The log layer: MCAP recording and reading, codecs between artifacts and Foxglove
//! well-known messages, the Rerun mirror, and the `inspect`, `diff` and `merge` tools over recordings.

pub mod codec;
pub mod diff;
pub mod error;
pub mod inspect;
pub mod merge;
pub mod mirror;
pub mod reader;
pub mod recorder;
pub mod records;
pub mod recover;
pub mod retention;
pub mod topics;
