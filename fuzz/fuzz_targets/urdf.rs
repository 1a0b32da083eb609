//! Fuzzes the URDF reader and NAO's model on top of it (joints, limits, the collision model's
//! links): a robot or an error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(model) = engine::robot::RobotModel::from_urdf_str(text, "fuzz.urdf") {
        let q = vec![0.1; model.joints.len()];
        let _ = model.forward_kinematics(&q);
        if let Ok(nao) = engine::robot::Nao::from_model(model) {
            let _ = nao.contact(&[0.0; 14]);
        }
    }
});
