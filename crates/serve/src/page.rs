//! The viewer as one self-contained HTML file (`ohgesture view --html`, the demo's `viewer.html`).
//! Browsers refuse ES modules from neighbouring files of a page opened from disk (file://), so
//! three.js, the viewer and the motions travel inside the page: the modules as data: URLs behind an
//! import map, the motions and the speech as data: URLs in an inline configuration.

use crate::assets;
use crate::view::ViewFiles;
use base64::Engine;
use serde_json::json;

/// `data:<type>;base64,<bytes>`.
fn data_url(content_type: &str, bytes: &[u8]) -> String {
    format!("data:{content_type};base64,{}", base64::engine::general_purpose::STANDARD.encode(bytes))
}

/// JSON that cannot close the `<script>` element it sits in.
fn script_json(value: &serde_json::Value) -> String {
    value.to_string().replace("</", "<\\/")
}

impl ViewFiles {
    /// The viewer page with everything it shows inline: open it from disk in any current browser.
    pub fn standalone_html(&self) -> String {
        let js = |source: &str| data_url("text/javascript", source.as_bytes());
        // A module loaded from a data: URL has no base to resolve `./three.core.js` against: name it.
        let module =
            assets::source("/vendor/three/three.module.js").replace("'./three.core.js'", "'three/core'");
        let loader = assets::source("/vendor/three/loaders/GLTFLoader.js")
            .replace("'../utils/BufferGeometryUtils.js'", "'three/addons/utils/BufferGeometryUtils.js'")
            .replace("'../utils/SkeletonUtils.js'", "'three/addons/utils/SkeletonUtils.js'");
        let addon = |path: &str| js(assets::source(&format!("/vendor/three/{path}")));
        let imports = json!({ "imports": {
            "three": js(&module),
            "three/core": js(assets::source("/vendor/three/three.core.js")),
            "three/addons/BVHLoader.js": addon("BVHLoader.js"),
            "three/addons/OrbitControls.js": addon("OrbitControls.js"),
            "three/addons/loaders/GLTFLoader.js": js(&loader),
            "three/addons/utils/BufferGeometryUtils.js": addon("utils/BufferGeometryUtils.js"),
            "three/addons/utils/SkeletonUtils.js": addon("utils/SkeletonUtils.js"),
        }});
        let text = |t: &str| data_url("text/plain;charset=utf-8", t.as_bytes());
        let characters: Vec<String> = self.characters()[..1 + usize::from(self.compare.is_some())]
            .iter()
            .map(|glb| data_url("model/gltf-binary", glb))
            .collect();
        let config = json!({
            "motion": text(&self.motion),
            "compare": self.compare.as_deref().map(text),
            "characters": characters,
            "own_materials": [self.character.is_some(), false],
            "unit_m": rig::GlbOptions::default().unit_m,
            "audio": self.audio.as_ref().map(|(bytes, content_type)| data_url(content_type, bytes)),
            "emotion": self.emotion,
            "upload": false,
        });
        let page = assets::source("/");
        let map_start = page.find(IMPORT_MAP).map_or(0, |i| i + IMPORT_MAP.len());
        let map_end = page[map_start..].find("</script>").map_or(map_start, |i| map_start + i);
        let scripts = format!(
            "<script>window.OHG_CONFIG = {};</script>\n<script type=\"module\">\n{}</script>",
            script_json(&config),
            assets::source("/viewer.js")
        );
        format!("{}\n{}\n{}", &page[..map_start], script_json(&imports), &page[map_end..])
            .replace(VIEWER_SCRIPT, &scripts)
    }
}

/// The opening tag of the page's import map.
const IMPORT_MAP: &str = "<script type=\"importmap\">";
/// The served page's viewer script, replaced by the inline one.
const VIEWER_SCRIPT: &str = "<script type=\"module\" src=\"/viewer.js\"></script>";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_page_is_self_contained() {
        let files = ViewFiles {
            motion: "HIERARCHY </script> x".into(),
            compare: None,
            audio: Some((vec![1, 2, 3], "audio/wav")),
            emotion: Some("</script><b>sad".into()),
            character: None,
        };
        let page = files.standalone_html();
        assert!(assets::source("/").contains(IMPORT_MAP) && assets::source("/").contains(VIEWER_SCRIPT));
        assert!(
            !page.contains("/viewer.js") && !page.contains("/vendor/") && !page.contains("config.json\")")
        );
        assert!(page.contains("window.OHG_CONFIG = {") && page.contains("data:audio/wav;base64,AQID"));
        // Exactly the page's own script elements close: the import map, the configuration, the viewer.
        assert_eq!(page.matches("</script>").count(), 3, "an inline value closed a script element");
        assert!(page.contains("\"three/core\":\"data:text/javascript;base64,"));
        assert!(page.contains("import * as THREE from 'three';"));
    }
}
