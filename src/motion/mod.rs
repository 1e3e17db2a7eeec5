//! Motion representation: the floor every other module builds on.
pub mod skeleton;
