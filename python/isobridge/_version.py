"""The package's version (the Rust crates' version too: Cargo.toml), recorded in every run's meta.json."""

__version__ = "0.1.0"
