//! Writes the arm's MJCF (the model MuJoCo simulates) from the parameter table in
//! [`crate::arm`]. Scenes include it with `<include file="../arm/lwr.xml"/>`.

use std::fmt::{self, Display, Formatter};

use crate::arm::{Arm, Body, Finish, HOME};
use crate::numbers::Numbers;

/// Simulation time step, s.
pub const TIMESTEP: f64 = 0.002;

/// The MJCF of an arm, rooted at the world origin (the arm's base frame is the world
/// frame): joints `joint_1`..`joint_7` with limits, position servos `servo_1`..`servo_7`
/// with gravity compensation routed through the actuators, the site `hand` at the
/// URDF's `tool` frame, and the keyframe `home`. Every arm geom has `contype="2"
/// conaffinity="0"`: the arm never collides with itself, and collides with scene
/// obstacles that have `contype="1" conaffinity="2"`. Angles are in radians (the
/// compiler setting applies to the including scene too). Formatting it gives the text.
#[derive(Debug, Clone, Copy)]
pub struct Mjcf<'a>(pub &'a Arm);

impl Display for Mjcf<'_> {
    fn fmt(&self, f: &mut Formatter<'_>) -> fmt::Result {
        let arm = self.0;
        writeln!(f, "<!-- {} -->", crate::GENERATED_NOTICE)?;
        writeln!(f, r#"<mujoco model="{}">"#, arm.name)?;
        writeln!(f, r#"  <compiler angle="radian" autolimits="true"/>"#)?;
        // implicitfast integrates the servos' damping implicitly, which keeps the stiff
        // wrist servos stable at this step.
        writeln!(
            f,
            r#"  <option timestep="{TIMESTEP}" integrator="implicitfast"/>"#
        )?;
        writeln!(f, "  <visual>")?;
        writeln!(f, r#"    <global offwidth="1280" offheight="960"/>"#)?;
        writeln!(f, "  </visual>")?;
        writeln!(f, "  <default>")?;
        writeln!(f, r#"    <default class="{}">"#, arm.name)?;
        writeln!(f, r#"      <joint type="hinge" actuatorgravcomp="true"/>"#)?;
        writeln!(
            f,
            r#"      <geom contype="2" conaffinity="0" condim="3" group="2"/>"#
        )?;
        writeln!(f, r#"      <site group="3"/>"#)?;
        writeln!(f, "    </default>")?;
        writeln!(f, "  </default>")?;
        writeln!(f, "  <asset>")?;
        for finish in Finish::ALL {
            writeln!(
                f,
                r#"    <material name="{}" rgba="{}" specular="0.4" shininess="0.5"/>"#,
                finish.material(),
                Numbers(&finish.rgba())
            )?;
        }
        writeln!(f, "  </asset>")?;

        writeln!(f, "  <worldbody>")?;
        writeln!(
            f,
            r#"    <body name="{}" childclass="{}">"#,
            arm.base.name, arm.name
        )?;
        write_mass_and_shell(f, &arm.base, 3)?;
        for (depth, link) in (4..).zip(&arm.links) {
            let joint = &link.joint;
            let (lower, upper) = joint.range();
            let pad = "  ".repeat(depth - 1);
            writeln!(
                f,
                r#"{pad}<body name="{}" pos="{}" gravcomp="1">"#,
                link.body.name,
                Numbers(&link.origin)
            )?;
            writeln!(
                f,
                r#"{pad}  <joint name="{}" axis="{}" range="{lower} {upper}" armature="{}" damping="{}" actuatorfrcrange="{} {}"/>"#,
                joint.name,
                Numbers(&joint.axis.unit()),
                joint.armature,
                joint.damping,
                -joint.effort,
                joint.effort
            )?;
            write_mass_and_shell(f, &link.body, depth)?;
        }
        let tool = &arm.tool;
        let depth = 4 + arm.links.len();
        let pad = "  ".repeat(depth - 1);
        writeln!(
            f,
            r#"{pad}<body name="{}" pos="{}" gravcomp="1">"#,
            tool.body.name,
            Numbers(&tool.origin)
        )?;
        write_mass_and_shell(f, &tool.body, depth)?;
        writeln!(
            f,
            r#"{pad}  <site name="{}" pos="0 0 0" size="0.012" rgba="0.1 0.8 0.2 1"/>"#,
            tool.site
        )?;
        for depth in (3..=depth).rev() {
            writeln!(f, "{}</body>", "  ".repeat(depth - 1))?;
        }
        writeln!(f, "  </worldbody>")?;

        writeln!(f, "  <actuator>")?;
        for link in &arm.links {
            let joint = &link.joint;
            let (lower, upper) = joint.range();
            writeln!(
                f,
                r#"    <position name="{}" class="{}" joint="{}" kp="{}" kv="{}" ctrlrange="{lower} {upper}"/>"#,
                joint.servo,
                arm.name,
                joint.name,
                joint.kp(),
                joint.kv()
            )?;
        }
        writeln!(f, "  </actuator>")?;
        writeln!(f, "  <keyframe>")?;
        writeln!(
            f,
            r#"    <key name="home" qpos="{0}" ctrl="{0}"/>"#,
            Numbers(&HOME)
        )?;
        writeln!(f, "  </keyframe>")?;
        writeln!(f, "</mujoco>")
    }
}

/// A body's explicit inertial (the same numbers as the URDF's) and its shell geom.
fn write_mass_and_shell(f: &mut Formatter<'_>, body: &Body, depth: usize) -> fmt::Result {
    let pad = "  ".repeat(depth);
    let shell = &body.shell;
    writeln!(
        f,
        r#"{pad}<inertial pos="{}" mass="{}" diaginertia="{}"/>"#,
        Numbers(&body.centre_of_mass()),
        body.mass,
        Numbers(&body.principal_inertia())
    )?;
    writeln!(
        f,
        r#"{pad}<geom name="{}_shell" type="{}" fromto="0 0 {} 0 0 {}" size="{}" material="{}"/>"#,
        body.name,
        if shell.rounded { "capsule" } else { "cylinder" },
        shell.z_from,
        shell.z_to,
        shell.radius,
        shell.finish.material()
    )
}
