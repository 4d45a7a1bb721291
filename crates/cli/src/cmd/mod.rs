//! One module per subcommand group.
pub mod audio;
pub mod bvh;
pub mod checkpoint;
pub mod corpus;
pub mod demo;
pub mod eval;
pub mod export;
pub mod features;
pub mod generate;
pub mod model;
pub mod prepare;
pub mod retarget;
pub mod serve;
pub mod text;
pub mod train;
pub mod transcribe;
