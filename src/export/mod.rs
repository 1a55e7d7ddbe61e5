//! A plan written out: the paper's per-story bitmap (PNG), vector plans
//! (SVG), GeoJSON, DXF and IFC. Coordinates stay in the project frame
//! (metres).

mod bitmap;
pub mod dxf;
pub mod geojson;
pub mod ifc;
pub mod svg;

use std::path::{Path, PathBuf};

use crate::fit::Plan;

pub use bitmap::story_bitmap;

#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Encode { path: String, message: String },
    #[error("{path}: unknown plan format (use .json, .png, .svg, .geojson, .dxf or .ifc)")]
    UnknownFormat { path: String },
    #[error("the plan has no story {0}")]
    NoSuchStory(usize),
}

/// `plan.png` for story 2 is `plan.story2.png`.
pub fn story_path(path: &Path, story: usize) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!("{stem}.story{story}.{ext}"))
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> ExportError + '_ {
    move |source| ExportError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// Writes `plan` in the format `path`'s extension names. Per-story formats
/// (PNG, SVG) write one file per story unless `story` picks one. Returns
/// the files written.
pub fn write(plan: &Plan, path: &Path, story: Option<usize>) -> Result<Vec<PathBuf>, ExportError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    if let Some(k) = story
        && !plan.stories.iter().any(|s| s.index == k)
    {
        return Err(ExportError::NoSuchStory(k));
    }
    match ext.as_str() {
        "json" => {
            let text = serde_json::to_string_pretty(plan).map_err(|e| ExportError::Encode {
                path: path.display().to_string(),
                message: e.to_string(),
            })?;
            std::fs::write(path, text + "\n").map_err(io_err(path))?;
            Ok(vec![path.to_path_buf()])
        }
        "geojson" => {
            std::fs::write(path, geojson::render(plan)).map_err(io_err(path))?;
            Ok(vec![path.to_path_buf()])
        }
        "dxf" => {
            dxf::write(plan, path)?;
            Ok(vec![path.to_path_buf()])
        }
        "ifc" => {
            let name = path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            std::fs::write(path, ifc::render(plan, &name)).map_err(io_err(path))?;
            Ok(vec![path.to_path_buf()])
        }
        "png" | "svg" => {
            let stories: Vec<usize> = match story {
                Some(k) => vec![k],
                None => plan.stories.iter().map(|s| s.index).collect(),
            };
            let mut written = Vec::new();
            for k in stories {
                let out = if story.is_some() || plan.stories.len() == 1 {
                    path.to_path_buf()
                } else {
                    story_path(path, k)
                };
                if ext == "png" {
                    story_bitmap(plan, k)
                        .save(&out)
                        .map_err(|e| ExportError::Encode {
                            path: out.display().to_string(),
                            message: e.to_string(),
                        })?;
                } else {
                    std::fs::write(&out, svg::render(plan, k)).map_err(io_err(&out))?;
                }
                written.push(out);
            }
            Ok(written)
        }
        _ => Err(ExportError::UnknownFormat {
            path: path.display().to_string(),
        }),
    }
}
