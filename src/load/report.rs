//! What a load gives back besides the scene: warnings and descriptions for `prtracer info`, and
//! the counter that folds repeated warnings into one line.

use super::options::Format;
use crate::scene::Scene;

/// What a loader learnt besides the scene itself: warnings and descriptions for `prtracer info`.
#[derive(Clone, Debug, Default)]
pub struct LoadReport {
    /// The format the file was read as.
    pub format: Option<Format>,
    /// Problems that did not stop the load (each names what it is about).
    pub warnings: Vec<String>,
    /// One line per scene material: where it came from in the file and how it was mapped.
    pub material_sources: Vec<String>,
    /// One line per scene camera: the glTF camera and node it came from.
    pub camera_sources: Vec<String>,
    /// One line per scene light: the glTF light and node it came from, with its file units.
    pub light_sources: Vec<String>,
    /// Texture images read and decoded (or tried): only those the scene's materials use.
    pub images_decoded: usize,
}

/// A loaded scene with its report.
#[derive(Clone, Debug)]
pub struct Loaded {
    /// The scene.
    pub scene: Scene,
    /// Warnings and descriptions.
    pub report: LoadReport,
}

/// Collects warnings that repeat (one line per kind with a count, not one per occurrence).
#[derive(Debug, Default)]
pub(crate) struct WarningCounter {
    kinds: Vec<(String, usize, Option<String>)>,
}

impl WarningCounter {
    /// Counts one occurrence of `kind`; `example` describes the first one.
    pub(crate) fn add(&mut self, kind: &str, example: impl FnOnce() -> String) {
        match self.kinds.iter_mut().find(|(k, _, _)| k == kind) {
            Some(e) => e.1 += 1,
            None => self.kinds.push((kind.to_string(), 1, Some(example()))),
        }
    }

    /// Counts `n` occurrences of `kind` (none when `n` is 0); `example` describes the first.
    pub(crate) fn add_n(&mut self, kind: &str, n: usize, example: impl FnOnce() -> String) {
        if n == 0 {
            return;
        }
        match self.kinds.iter_mut().find(|(k, _, _)| k == kind) {
            Some(e) => e.1 += n,
            None => self.kinds.push((kind.to_string(), n, Some(example()))),
        }
    }

    /// Adds the warnings `other` counted, as if they had been added here one by one after
    /// those already counted (kinds keep the order of their first occurrence).
    pub(crate) fn absorb(&mut self, other: WarningCounter) {
        for (kind, n, example) in other.kinds {
            match self.kinds.iter_mut().find(|(k, _, _)| *k == kind) {
                Some(e) => e.1 += n,
                None => self.kinds.push((kind, n, example)),
            }
        }
    }

    /// Appends one line per kind to `out`.
    pub(crate) fn flush_into(self, out: &mut Vec<String>) {
        for (kind, n, example) in self.kinds {
            match example {
                Some(e) if n == 1 => out.push(format!("{kind}: {e}")),
                Some(e) => out.push(format!("{n} × {kind} (first: {e})")),
                None => out.push(format!("{n} × {kind}")),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn warning_counter_aggregates() {
        let mut w = WarningCounter::default();
        w.add("concave polygon", || "line 3".into());
        w.add("concave polygon", || "line 9".into());
        w.add("line primitive skipped", || "mesh 0".into());
        let mut out = Vec::new();
        w.flush_into(&mut out);
        assert_eq!(out, vec!["2 × concave polygon (first: line 3)", "line primitive skipped: mesh 0"]);
    }
}
