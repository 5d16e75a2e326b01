//! The content-addressed cache: objects by blake3 hash, one record per stage key, locks per
//! key, a stat cache for file hashes, and garbage collection.
