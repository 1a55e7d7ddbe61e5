//! Errors of point-cloud files: every one names the file and where in it
//! (line for text formats, byte offset for binary ones) it went wrong.

use std::fmt;

#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The operating system refused: not found, permission, disk full.
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    /// The content is not what its format requires.
    #[error("{path}: {location}: {message}")]
    Format {
        path: String,
        location: Location,
        message: String,
    },
    /// The file is well formed but asks for something we do not do.
    #[error("{path}: {message}")]
    Unsupported { path: String, message: String },
}

/// Where in a file a problem is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Location {
    Line(u64),
    Byte(u64),
    /// Structures that are not laid out as lines or bytes (E57's XML tree).
    Whole,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Line(n) => write!(f, "line {n}"),
            Location::Byte(n) => write!(f, "byte {n}"),
            Location::Whole => write!(f, "file structure"),
        }
    }
}

impl FileError {
    /// True when the input is at fault (exit code 2), false when the system
    /// is (exit code 1).
    pub fn is_bad_input(&self) -> bool {
        match self {
            FileError::Io { source, .. } => matches!(
                source.kind(),
                std::io::ErrorKind::NotFound
                    | std::io::ErrorKind::InvalidData
                    | std::io::ErrorKind::UnexpectedEof
                    | std::io::ErrorKind::IsADirectory
            ),
            FileError::Format { .. } | FileError::Unsupported { .. } => true,
        }
    }

    pub fn location(&self) -> Option<Location> {
        match self {
            FileError::Format { location, .. } => Some(*location),
            _ => None,
        }
    }
}

/// The name a reader or writer reports its errors under.
#[derive(Debug, Clone)]
pub struct Origin(pub String);

impl Origin {
    pub fn new(name: impl Into<String>) -> Origin {
        Origin(name.into())
    }

    pub fn io(&self, source: std::io::Error) -> FileError {
        FileError::Io {
            path: self.0.clone(),
            source,
        }
    }

    pub fn at_line(&self, line: u64, message: impl Into<String>) -> FileError {
        self.at(Location::Line(line), message)
    }

    pub fn at_byte(&self, offset: u64, message: impl Into<String>) -> FileError {
        self.at(Location::Byte(offset), message)
    }

    pub fn at(&self, location: Location, message: impl Into<String>) -> FileError {
        FileError::Format {
            path: self.0.clone(),
            location,
            message: message.into(),
        }
    }

    pub fn unsupported(&self, message: impl Into<String>) -> FileError {
        FileError::Unsupported {
            path: self.0.clone(),
            message: message.into(),
        }
    }
}
