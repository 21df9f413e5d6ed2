//! platoon broker.
pub mod cli { pub fn main() -> i32 { 0 } }
