//! The one parameter table of the 7-DoF arm, from which the URDF and the MJCF are
//! generated (so the two cannot describe different robots).
//!
//! A KUKA LWR 4+ class arm written from its public kinematics: the distances between
//! joint origins along the chain are 0.3105 m (base to joint 2), 0.40 m (joint 2 to
//! joint 4), 0.39 m (joint 4 to joint 6) and 0.078 m (joint 6 to the flange); the joint
//! axes alternate z, y, z, y, z, y, z; the odd joints turn ±170°, the even ones ±120°.
//! At the zero posture every link frame is parallel to the base frame and the chain
//! stands straight up along +z, so each link only needs a translation from its parent.

/// The axis a revolute joint turns about, in its link's frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// The link's z axis (the long axis of the arm at the zero posture).
    Z,
    /// The link's y axis.
    Y,
}

impl Axis {
    /// The unit vector of the axis.
    pub fn unit(self) -> [f64; 3] {
        match self {
            Axis::Z => [0.0, 0.0, 1.0],
            Axis::Y => [0.0, 1.0, 0.0],
        }
    }
}

/// Which appearance a body has (the MJCF defines one material per variant).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Finish {
    /// The light grey of the base, the joint drums and the flange.
    Light,
    /// The orange of the link shells.
    Orange,
    /// The dark grey of the tool.
    Dark,
}

impl Finish {
    /// Every finish, in the order the materials are written.
    pub const ALL: [Finish; 3] = [Finish::Light, Finish::Orange, Finish::Dark];

    /// The material name used in both generated files.
    pub fn material(self) -> &'static str {
        match self {
            Finish::Light => "lwr_light",
            Finish::Orange => "lwr_orange",
            Finish::Dark => "lwr_dark",
        }
    }

    /// Red, green, blue, alpha.
    pub fn rgba(self) -> [f64; 4] {
        match self {
            Finish::Light => [0.86, 0.87, 0.88, 1.0],
            Finish::Orange => [0.95, 0.47, 0.13, 1.0],
            Finish::Dark => [0.22, 0.23, 0.25, 1.0],
        }
    }
}

/// The solid of a body: a cylinder (the MJCF rounds link shells into capsules) along
/// the body's z axis, from `z_from` to `z_to` in the body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shell {
    /// Radius, m.
    pub radius: f64,
    /// Start of the segment along z, m.
    pub z_from: f64,
    /// End of the segment along z, m.
    pub z_to: f64,
    /// Capsule (rounded ends) in the MJCF, or a flat cylinder.
    pub rounded: bool,
    /// Appearance.
    pub finish: Finish,
}

impl Shell {
    /// Length of the cylinder, m.
    pub fn length(&self) -> f64 {
        self.z_to - self.z_from
    }

    /// Centre of the cylinder along z, m.
    pub fn z_mid(&self) -> f64 {
        0.5 * (self.z_from + self.z_to)
    }
}

/// A rigid body of the arm with its mass properties.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    /// Link name (URDF link, MJCF body).
    pub name: &'static str,
    /// Mass, kg.
    pub mass: f64,
    /// Geometry; the inertia is that of a solid cylinder of this shape and mass.
    pub shell: Shell,
}

impl Body {
    /// Centre of mass in the body frame: the middle of the shell.
    pub fn centre_of_mass(&self) -> [f64; 3] {
        [0.0, 0.0, self.shell.z_mid()]
    }

    /// Principal moments of inertia about the centre of mass (x, y, z), kg m², of a
    /// solid cylinder: m(3r² + L²)/12 across, m r²/2 along its axis.
    pub fn principal_inertia(&self) -> [f64; 3] {
        let (m, r, l) = (self.mass, self.shell.radius, self.shell.length());
        let across = m * (3.0 * r * r + l * l) / 12.0;
        [across, across, 0.5 * m * r * r]
    }
}

/// A revolute joint with its limits, drive and position servo.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Joint {
    /// Joint name (URDF joint, MJCF joint).
    pub name: &'static str,
    /// Position actuator name in the MJCF.
    pub servo: &'static str,
    /// Rotation axis in the child link's frame.
    pub axis: Axis,
    /// Symmetric position limit: the joint moves in [-limit, limit], rad.
    pub limit: f64,
    /// Torque limit, N m (applies to servo plus gravity compensation in MuJoCo).
    pub effort: f64,
    /// Velocity limit, rad/s (URDF only: MuJoCo has no joint velocity limits).
    pub velocity: f64,
    /// Reflected rotor inertia of the drive, kg m².
    pub armature: f64,
    /// Viscous friction of the drive, N m s/rad.
    pub damping: f64,
    /// The largest inertia the joint sees over the workspace (the diagonal entry of
    /// MuJoCo's joint-space mass matrix `qM`, armature included, maximised over 1000
    /// random postures), kg m²: the servo is tuned for it.
    pub servo_inertia: f64,
}

/// Servo bandwidth, rad/s. At 150 rad/s a 4 s minimum-jerk reach moving every joint by
/// up to 0.8 rad lags at most about 6 mm at the hand (velocity lag 2/ω of a critically
/// damped position servo), while ω·timestep = 0.3 keeps the 2 ms step stable.
pub const SERVO_BANDWIDTH: f64 = 150.0;

impl Joint {
    /// The joint's range as (lower, upper), rad.
    pub fn range(&self) -> (f64, f64) {
        (-self.limit, self.limit)
    }

    /// Servo stiffness kp = I ω², N m/rad.
    pub fn kp(&self) -> f64 {
        self.servo_inertia * SERVO_BANDWIDTH * SERVO_BANDWIDTH
    }

    /// Servo damping kv = 2 I ω (critical damping), N m s/rad.
    pub fn kv(&self) -> f64 {
        2.0 * self.servo_inertia * SERVO_BANDWIDTH
    }
}

/// A moving link: the body and the joint that connects it to the previous link.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Link {
    /// The body moved by `joint`.
    pub body: Body,
    /// The joint between the previous link and this one.
    pub joint: Joint,
    /// Position of the joint (and of this link's frame) in the previous link's frame, m.
    pub origin: [f64; 3],
}

/// The tool: a fixed link beyond the flange whose frame is the hand (z out of the flange).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tool {
    /// The tool's body (URDF link `tool`, MJCF body `tool`).
    pub body: Body,
    /// The fixed URDF joint from the last link to the tool.
    pub joint: &'static str,
    /// The MJCF site at the tool frame.
    pub site: &'static str,
    /// Position of the tool frame in the last link's frame, m.
    pub origin: [f64; 3],
}

/// The whole arm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arm {
    /// Robot / model name.
    pub name: &'static str,
    /// The fixed base: its frame is the robot's root (and MuJoCo's world) frame.
    pub base: Body,
    /// The seven moving links from the base to the flange.
    pub links: [Link; 7],
    /// The tool frame beyond the flange.
    pub tool: Tool,
}

/// Number of joints.
pub const N_JOINTS: usize = 7;

const DEG: f64 = std::f64::consts::PI / 180.0;

/// Viscous friction of every drive, N m s/rad.
const DRIVE_DAMPING: f64 = 0.5;

const fn link_shell(radius: f64, length: f64) -> Shell {
    Shell {
        radius,
        z_from: 0.0,
        z_to: length,
        rounded: true,
        finish: Finish::Orange,
    }
}

/// The arm. Masses after the LWR 4+ (14.6 kg moving here), torque and velocity limits
/// after its data sheet.
pub const ARM: Arm = Arm {
    name: "lwr",
    base: Body {
        name: "base",
        mass: 4.0,
        shell: Shell {
            radius: 0.075,
            z_from: 0.0,
            z_to: 0.11,
            rounded: false,
            finish: Finish::Light,
        },
    },
    links: [
        Link {
            body: Body {
                name: "link_1",
                mass: 2.7,
                shell: link_shell(0.065, 0.2005),
            },
            joint: Joint {
                name: "joint_1",
                servo: "servo_1",
                axis: Axis::Z,
                limit: 170.0 * DEG,
                effort: 176.0,
                velocity: 110.0 * DEG,
                armature: 0.30,
                damping: DRIVE_DAMPING,
                servo_inertia: 3.6,
            },
            origin: [0.0, 0.0, 0.11],
        },
        Link {
            body: Body {
                name: "link_2",
                mass: 2.7,
                shell: link_shell(0.065, 0.20),
            },
            joint: Joint {
                name: "joint_2",
                servo: "servo_2",
                axis: Axis::Y,
                limit: 120.0 * DEG,
                effort: 176.0,
                velocity: 110.0 * DEG,
                armature: 0.30,
                damping: DRIVE_DAMPING,
                servo_inertia: 3.6,
            },
            origin: [0.0, 0.0, 0.2005],
        },
        Link {
            body: Body {
                name: "link_3",
                mass: 2.7,
                shell: link_shell(0.06, 0.20),
            },
            joint: Joint {
                name: "joint_3",
                servo: "servo_3",
                axis: Axis::Z,
                limit: 170.0 * DEG,
                effort: 100.0,
                velocity: 128.0 * DEG,
                armature: 0.20,
                damping: DRIVE_DAMPING,
                servo_inertia: 0.81,
            },
            origin: [0.0, 0.0, 0.20],
        },
        Link {
            body: Body {
                name: "link_4",
                mass: 2.7,
                shell: link_shell(0.06, 0.20),
            },
            joint: Joint {
                name: "joint_4",
                servo: "servo_4",
                axis: Axis::Y,
                limit: 120.0 * DEG,
                effort: 100.0,
                velocity: 128.0 * DEG,
                armature: 0.20,
                damping: DRIVE_DAMPING,
                servo_inertia: 0.80,
            },
            origin: [0.0, 0.0, 0.20],
        },
        Link {
            body: Body {
                name: "link_5",
                mass: 1.7,
                shell: link_shell(0.055, 0.19),
            },
            joint: Joint {
                name: "joint_5",
                servo: "servo_5",
                axis: Axis::Z,
                limit: 170.0 * DEG,
                effort: 100.0,
                velocity: 204.0 * DEG,
                armature: 0.10,
                damping: DRIVE_DAMPING,
                servo_inertia: 0.11,
            },
            origin: [0.0, 0.0, 0.20],
        },
        Link {
            body: Body {
                name: "link_6",
                mass: 1.6,
                shell: link_shell(0.05, 0.078),
            },
            joint: Joint {
                name: "joint_6",
                servo: "servo_6",
                axis: Axis::Y,
                limit: 120.0 * DEG,
                effort: 38.0,
                velocity: 184.0 * DEG,
                armature: 0.05,
                damping: DRIVE_DAMPING,
                servo_inertia: 0.059,
            },
            origin: [0.0, 0.0, 0.19],
        },
        Link {
            body: Body {
                name: "link_7",
                mass: 0.3,
                shell: Shell {
                    radius: 0.045,
                    z_from: -0.015,
                    z_to: 0.0,
                    rounded: false,
                    finish: Finish::Light,
                },
            },
            joint: Joint {
                name: "joint_7",
                servo: "servo_7",
                axis: Axis::Z,
                limit: 170.0 * DEG,
                effort: 38.0,
                velocity: 184.0 * DEG,
                armature: 0.05,
                damping: DRIVE_DAMPING,
                servo_inertia: 0.050,
            },
            origin: [0.0, 0.0, 0.078],
        },
    ],
    tool: Tool {
        body: Body {
            name: "tool",
            mass: 0.2,
            shell: Shell {
                radius: 0.02,
                z_from: -0.08,
                z_to: 0.0,
                rounded: true,
                finish: Finish::Dark,
            },
        },
        joint: "tool_joint",
        site: "hand",
        origin: [0.0, 0.0, 0.08],
    },
};

/// The home posture, rad: elbow bent up, the hand about 0.6 m in front of the base at
/// 0.36 m height pointing straight down (joint 6 = π - joint 2 - joint 4), every joint
/// well inside its limits and away from the stretched-arm and aligned-wrist
/// singularities.
pub const HOME: [f64; N_JOINTS] = [0.0, 0.6, 0.0, 1.3, 0.0, std::f64::consts::PI - 1.9, 0.0];
