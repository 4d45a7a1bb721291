//! One module per subcommand group.
pub mod audio;
pub mod bvh;
pub mod eval;
pub mod features;
pub mod generate;
pub mod model;
pub mod serve;
pub mod text;
