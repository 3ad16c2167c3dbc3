//! The toolkit's MuJoCo models as scenes: the Panda's shipped MJCF loaded, and MJCF text edited
//! to put objects into it (bodies into the world body, sections such as `<asset>` before the end).

use super::scene::Scene;
use crate::robot::panda::{HAND_MJCF, PANDA_MJCF};
use crate::{Error, Result};

/// The arm alone as a MuJoCo scene (no floor, gravity on).
pub fn panda_scene() -> Result<Scene> {
    Scene::from_xml_str(PANDA_MJCF, "mjcf/panda.xml")
}

/// MJCF text of the arm with `worldbody_xml` (bodies, geoms, lights) added to its world body,
/// for scenes with objects; load it with [`Scene::from_xml_str`].
pub fn panda_scene_xml_with(worldbody_xml: &str) -> Result<String> {
    insert_into_worldbody(PANDA_MJCF, worldbody_xml, "mjcf/panda.xml")
}

/// MJCF text of the floating hand with `worldbody_xml` added to its world body.
pub fn hand_scene_xml_with(worldbody_xml: &str) -> Result<String> {
    insert_into_worldbody(HAND_MJCF, worldbody_xml, "mjcf/hand.xml")
}

/// Adds top-level MJCF sections (an `<asset>`, a `<contact>`, ...) to a model's text, before its
/// closing `</mujoco>`; MJCF merges repeated sections.
pub fn add_sections(mjcf: &str, sections_xml: &str) -> Result<String> {
    let Some(at) = mjcf.rfind("</mujoco>") else {
        return Err(Error::invalid("MJCF text", "has no </mujoco>"));
    };
    Ok(format!(
        "{}{sections_xml}
{}",
        &mjcf[..at],
        &mjcf[at..]
    ))
}

fn insert_into_worldbody(mjcf: &str, worldbody_xml: &str, origin: &str) -> Result<String> {
    insert_before_last(mjcf, "</worldbody>", worldbody_xml, origin)
}

/// `xml` inserted before the last `closing` tag of `mjcf` (named `origin` in errors).
fn insert_before_last(mjcf: &str, closing: &str, xml: &str, origin: &str) -> Result<String> {
    let Some(at) = mjcf.rfind(closing) else {
        return Err(Error::invalid(format!("MJCF {origin}"), format!("has no {closing}")));
    };
    Ok(format!("{}{xml}\n{}", &mjcf[..at], &mjcf[at..]))
}
