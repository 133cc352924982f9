//! Writes the arm's URDF (the description the FMU ships and computes its kinematics
//! from) from the parameter table in [`crate::arm`].

use std::fmt::{self, Display, Formatter};

use crate::arm::{Arm, Body, Finish};
use crate::numbers::Numbers;

/// The URDF of an arm: links `base`, `link_1`..`link_7`, `tool`; revolute joints
/// `joint_1`..`joint_7` and the fixed `tool_joint`. It carries a `<mujoco>` element so
/// that MuJoCo's URDF importer keeps the fixed `tool` link instead of fusing it away.
/// Formatting it (`to_string()`) gives the file's text.
#[derive(Debug, Clone, Copy)]
pub struct Urdf<'a>(pub &'a Arm);

impl Display for Urdf<'_> {
    fn fmt(&self, f: &mut Formatter<'_>) -> fmt::Result {
        let arm = self.0;
        writeln!(f, r#"<?xml version="1.0"?>"#)?;
        writeln!(f, "<!-- {} -->", crate::GENERATED_NOTICE)?;
        writeln!(f, r#"<robot name="{}">"#, arm.name)?;
        writeln!(f, "  <mujoco>")?;
        writeln!(
            f,
            r#"    <compiler fusestatic="false" discardvisual="false"/>"#
        )?;
        writeln!(f, "  </mujoco>")?;
        for finish in Finish::ALL {
            writeln!(f, r#"  <material name="{}">"#, finish.material())?;
            writeln!(f, r#"    <color rgba="{}"/>"#, Numbers(&finish.rgba()))?;
            writeln!(f, "  </material>")?;
        }

        write_link(f, &arm.base)?;
        let mut parent = arm.base.name;
        for link in &arm.links {
            let joint = &link.joint;
            let (lower, upper) = joint.range();
            write_link(f, &link.body)?;
            write_joint_frame(
                f,
                joint.name,
                "revolute",
                parent,
                link.body.name,
                &link.origin,
            )?;
            writeln!(f, r#"    <axis xyz="{}"/>"#, Numbers(&joint.axis.unit()))?;
            writeln!(
                f,
                r#"    <limit lower="{lower}" upper="{upper}" effort="{}" velocity="{}"/>"#,
                joint.effort, joint.velocity
            )?;
            writeln!(
                f,
                r#"    <dynamics damping="{}" friction="0"/>"#,
                joint.damping
            )?;
            writeln!(f, "  </joint>")?;
            parent = link.body.name;
        }

        let tool = &arm.tool;
        write_link(f, &tool.body)?;
        write_joint_frame(f, tool.joint, "fixed", parent, tool.body.name, &tool.origin)?;
        writeln!(f, "  </joint>")?;
        writeln!(f, "</robot>")
    }
}

/// One `<link>` with its inertial, and the body's cylinder as visual and collision.
/// The opening of a `<joint>`: its name and type, the links it joins and its origin
/// (every frame of the arm is parallel to its parent's, so `rpy` is zero).
fn write_joint_frame(
    f: &mut Formatter<'_>,
    name: &str,
    kind: &str,
    parent: &str,
    child: &str,
    origin: &[f64; 3],
) -> fmt::Result {
    writeln!(f, r#"  <joint name="{name}" type="{kind}">"#)?;
    writeln!(f, r#"    <parent link="{parent}"/>"#)?;
    writeln!(f, r#"    <child link="{child}"/>"#)?;
    writeln!(f, r#"    <origin xyz="{}" rpy="0 0 0"/>"#, Numbers(origin))
}

fn write_link(f: &mut Formatter<'_>, body: &Body) -> fmt::Result {
    let shell = &body.shell;
    let [ixx, iyy, izz] = body.principal_inertia();
    writeln!(f, r#"  <link name="{}">"#, body.name)?;
    writeln!(f, "    <inertial>")?;
    writeln!(
        f,
        r#"      <origin xyz="{}" rpy="0 0 0"/>"#,
        Numbers(&body.centre_of_mass())
    )?;
    writeln!(f, r#"      <mass value="{}"/>"#, body.mass)?;
    writeln!(
        f,
        r#"      <inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/>"#
    )?;
    writeln!(f, "    </inertial>")?;
    let centre = Numbers(&[0.0, 0.0, shell.z_mid()]);
    let (radius, length) = (shell.radius, shell.length());
    for element in ["visual", "collision"] {
        writeln!(f, "    <{element}>")?;
        writeln!(f, r#"      <origin xyz="{centre}" rpy="0 0 0"/>"#)?;
        writeln!(
            f,
            r#"      <geometry><cylinder radius="{radius}" length="{length}"/></geometry>"#
        )?;
        if element == "visual" {
            writeln!(f, r#"      <material name="{}"/>"#, shell.finish.material())?;
        }
        writeln!(f, "    </{element}>")?;
    }
    writeln!(f, "  </link>")
}
