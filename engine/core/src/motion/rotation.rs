//! Rotation representations and the conversions between them: Euler angles in any order,
//! quaternions, matrices and the continuous 6D form of Zhou et al. (CVPR 2019).
//!
//! Euler angles follow BVH: a channel list `Zrotation Xrotation Yrotation` means the intrinsic
//! rotation `Rz(a) * Rx(b) * Ry(c)`. Angles are radians here.

use glam::{DMat3, DQuat, DVec3, EulerRot};

use super::skeleton::Channel;

/// An Euler angle convention: three axes composed intrinsically (as BVH does) or extrinsically.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct EulerOrder {
    /// Axis indices (0 = X, 1 = Y, 2 = Z) in the order they are listed.
    pub axes: [usize; 3],
    /// Extrinsic: rotations about the fixed frame's axes, so the matrix is `R3 * R2 * R1`.
    pub extrinsic: bool,
}

impl EulerOrder {
    /// An intrinsic order such as BVH's `ZXY`, from axis letters; `None` unless the
    /// string is three letters of X, Y, Z with no two neighbours equal.
    pub fn intrinsic(letters: &str) -> Option<EulerOrder> {
        let axes: Vec<usize> = letters
            .chars()
            .map(|c| match c.to_ascii_uppercase() {
                'X' => Some(0),
                'Y' => Some(1),
                'Z' => Some(2),
                _ => None,
            })
            .collect::<Option<_>>()?;
        let axes: [usize; 3] = axes.try_into().ok()?;
        (axes[0] != axes[1] && axes[1] != axes[2]).then_some(EulerOrder {
            axes,
            extrinsic: false,
        })
    }

    /// The intrinsic order of three rotation channels, as listed in a BVH joint.
    pub fn from_channels(channels: [Channel; 3]) -> Option<EulerOrder> {
        let axes = channels.map(Channel::axis);
        (channels.iter().all(|c| c.is_rotation()) && axes[0] != axes[1] && axes[1] != axes[2])
            .then_some(EulerOrder {
                axes,
                extrinsic: false,
            })
    }

    fn glam(self) -> EulerRot {
        use EulerRot::*;
        let intrinsic = match self.axes {
            [0, 1, 2] => XYZ,
            [0, 2, 1] => XZY,
            [1, 0, 2] => YXZ,
            [1, 2, 0] => YZX,
            [2, 0, 1] => ZXY,
            [2, 1, 0] => ZYX,
            [0, 1, 0] => XYX,
            [0, 2, 0] => XZX,
            [1, 0, 1] => YXY,
            [1, 2, 1] => YZY,
            [2, 0, 2] => ZXZ,
            [2, 1, 2] => ZYZ,
            _ => unreachable!("EulerOrder constructors only admit valid axis triples"),
        };
        if !self.extrinsic {
            return intrinsic;
        }
        match intrinsic {
            XYZ => XYZEx,
            XZY => XZYEx,
            YXZ => YXZEx,
            YZX => YZXEx,
            ZXY => ZXYEx,
            ZYX => ZYXEx,
            XYX => XYXEx,
            XZX => XZXEx,
            YXY => YXYEx,
            YZY => YZYEx,
            ZXZ => ZXZEx,
            _ => ZYZEx,
        }
    }
}

/// The unit rotation about axis `axis` (0 = X, 1 = Y, 2 = Z) by `angle` radians.
pub fn axis_rotation(axis: usize, angle: f64) -> DQuat {
    match axis {
        0 => DQuat::from_rotation_x(angle),
        1 => DQuat::from_rotation_y(angle),
        _ => DQuat::from_rotation_z(angle),
    }
}

/// Quaternion of Euler angles (radians) in the given order.
pub fn euler_to_quat(order: EulerOrder, angles: [f64; 3]) -> DQuat {
    DQuat::from_euler(order.glam(), angles[0], angles[1], angles[2])
}

/// Euler angles (radians) of a rotation in the given order; the middle angle lies in
/// [-pi/2, pi/2] for Tait-Bryan orders and [0, pi] for proper Euler orders.
pub fn quat_to_euler(order: EulerOrder, q: DQuat) -> [f64; 3] {
    let (a, b, c) = q.normalize().to_euler(order.glam());
    [a, b, c]
}

/// Rotation matrix of a quaternion.
pub fn quat_to_matrix(q: DQuat) -> DMat3 {
    DMat3::from_quat(q)
}

/// Quaternion of a rotation matrix (assumed orthonormal).
pub fn matrix_to_quat(m: DMat3) -> DQuat {
    DQuat::from_mat3(&m).normalize()
}

/// The 6D representation: the first two columns of the rotation matrix, column after column.
pub fn matrix_to_6d(m: DMat3) -> [f64; 6] {
    let (a, b) = (m.x_axis, m.y_axis);
    [a.x, a.y, a.z, b.x, b.y, b.z]
}

/// The rotation matrix nearest in the Gram-Schmidt sense to a 6D vector; any non-degenerate
/// input (the two 3-vectors neither zero nor parallel) gives a proper rotation.
/// Degenerate input falls back to the identity, so network outputs never yield NaN.
pub fn matrix_from_6d(v: [f64; 6]) -> DMat3 {
    let a = DVec3::new(v[0], v[1], v[2]);
    let b = DVec3::new(v[3], v[4], v[5]);
    let x = a.normalize_or_zero();
    if x == DVec3::ZERO {
        return DMat3::IDENTITY;
    }
    let y = (b - x * x.dot(b)).normalize_or_zero();
    if y == DVec3::ZERO {
        return DMat3::IDENTITY;
    }
    DMat3::from_cols(x, y, x.cross(y))
}

/// Quaternion of a 6D vector.
pub fn quat_from_6d(v: [f64; 6]) -> DQuat {
    matrix_to_quat(matrix_from_6d(v))
}

/// 6D vector of a quaternion.
pub fn quat_to_6d(q: DQuat) -> [f64; 6] {
    matrix_to_6d(quat_to_matrix(q))
}

/// Chooses, among the angle triples equivalent to `angles` (multiples of 2*pi per axis and,
/// for Tait-Bryan orders, the mirrored solution), the one nearest to `reference`, so that
/// resampled or converted Euler curves stay continuous.
pub fn nearest_equivalent_euler(
    order: EulerOrder,
    angles: [f64; 3],
    reference: [f64; 3],
) -> [f64; 3] {
    use std::f64::consts::PI;
    let unwrap = |a: f64, r: f64| a + (2.0 * PI) * ((r - a) / (2.0 * PI)).round();
    let proper = order.axes[0] == order.axes[2];
    let mirrored = if proper {
        [angles[0] + PI, -angles[1], angles[2] + PI]
    } else {
        [angles[0] + PI, PI - angles[1], angles[2] + PI]
    };
    let candidates = [angles, mirrored].map(|c| {
        [
            unwrap(c[0], reference[0]),
            unwrap(c[1], reference[1]),
            unwrap(c[2], reference[2]),
        ]
    });
    let distance = |c: &[f64; 3]| (0..3).map(|i| (c[i] - reference[i]).powi(2)).sum::<f64>();
    if distance(&candidates[1]) < distance(&candidates[0]) {
        candidates[1]
    } else {
        candidates[0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn orders() -> Vec<EulerOrder> {
        let mut out = Vec::new();
        for name in [
            "XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX", "XYX", "XZX", "YXY", "YZY", "ZXZ", "ZYZ",
        ] {
            let o = EulerOrder::intrinsic(name).unwrap();
            out.push(o);
            out.push(EulerOrder {
                extrinsic: true,
                ..o
            });
        }
        out
    }

    fn angles() -> Vec<[f64; 3]> {
        let mut out = Vec::new();
        let mut s = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..200 {
            let mut next = || {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                (s >> 11) as f64 / (1u64 << 53) as f64 * 6.0 - 3.0
            };
            out.push([next(), next(), next()]);
        }
        out.push([0.3, std::f64::consts::FRAC_PI_2, -0.4]);
        out.push([0.3, -std::f64::consts::FRAC_PI_2, 1.1]);
        out
    }

    #[test]
    fn intrinsic_order_is_the_product_of_axis_rotations_in_listed_order() {
        for name in ["XYZ", "ZXY", "YZX", "ZYX", "ZXZ"] {
            let o = EulerOrder::intrinsic(name).unwrap();
            let [a, b, c] = [0.3, -0.7, 1.2];
            let expected = axis_rotation(o.axes[0], a)
                * axis_rotation(o.axes[1], b)
                * axis_rotation(o.axes[2], c);
            let got = euler_to_quat(o, [a, b, c]);
            assert!(got.dot(expected).abs() > 1.0 - 1e-12, "{name}");
        }
    }

    #[test]
    fn extrinsic_order_reverses_the_product() {
        let o = EulerOrder {
            axes: [2, 0, 1],
            extrinsic: true,
        };
        let expected = axis_rotation(1, 1.2) * axis_rotation(0, -0.7) * axis_rotation(2, 0.3);
        assert!(euler_to_quat(o, [0.3, -0.7, 1.2]).dot(expected).abs() > 1.0 - 1e-12);
    }

    #[test]
    fn euler_round_trips_through_quaternion_for_every_order() {
        for o in orders() {
            for a in angles() {
                let q = euler_to_quat(o, a);
                let back = euler_to_quat(o, quat_to_euler(o, q));
                assert!(q.dot(back).abs() > 1.0 - 1e-9, "{o:?} {a:?}");
            }
        }
    }

    #[test]
    fn six_d_round_trips_and_orthonormalises() {
        for a in angles() {
            let q = euler_to_quat(EulerOrder::intrinsic("ZXY").unwrap(), a);
            let back = quat_from_6d(quat_to_6d(q));
            assert!(q.dot(back).abs() > 1.0 - 1e-12);
        }
        let m = matrix_from_6d([2.0, 0.1, 0.0, 0.3, 3.0, 0.2]);
        assert!((m.determinant() - 1.0).abs() < 1e-12);
        assert!((m.x_axis.dot(m.y_axis)).abs() < 1e-12);
        assert_eq!(matrix_from_6d([0.0; 6]), DMat3::IDENTITY);
        assert_eq!(
            matrix_from_6d([1.0, 0.0, 0.0, 2.0, 0.0, 0.0]),
            DMat3::IDENTITY
        );
    }

    #[test]
    fn matrix_and_quaternion_agree() {
        for a in angles() {
            let q = euler_to_quat(EulerOrder::intrinsic("YXZ").unwrap(), a);
            let m = quat_to_matrix(q);
            let v = DVec3::new(0.2, -1.0, 0.5);
            assert!((m * v - q * v).length() < 1e-12);
            assert!(matrix_to_quat(m).dot(q).abs() > 1.0 - 1e-12);
        }
    }

    #[test]
    fn nearest_equivalent_keeps_curves_continuous() {
        let o = EulerOrder::intrinsic("ZXY").unwrap();
        let reference = [3.1, 0.2, -3.0];
        let q = euler_to_quat(o, [3.2, 0.21, -3.05]);
        let raw = quat_to_euler(o, q);
        let near = nearest_equivalent_euler(o, raw, reference);
        assert!((near[0] - 3.2).abs() < 1e-9 && (near[1] - 0.21).abs() < 1e-9);
        assert!((near[2] + 3.05).abs() < 1e-9);
        assert!(euler_to_quat(o, near).dot(q).abs() > 1.0 - 1e-12);
    }

    #[test]
    fn invalid_orders_are_refused() {
        assert!(EulerOrder::intrinsic("XXY").is_none());
        assert!(EulerOrder::intrinsic("XY").is_none());
        assert!(EulerOrder::intrinsic("XYW").is_none());
    }
}
