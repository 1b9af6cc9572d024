//! Whatever bytes another process writes into shared memory, reading them through the
//! validating accessors never panics: every wire type is plain data (integers and floats only, no
//! `bool` or Rust enums), so any bit pattern is a value, and `validate` and the accessors must
//! cope with all of them.

use proptest::prelude::*;
use shm_types::*;

/// A value of `T` made of arbitrary bytes. Sound for the wire types: every field is an integer
/// or a float (or an array of them), for which every bit pattern is valid.
fn from_bytes<T: Copy>(bytes: &[u8]) -> T {
    assert!(bytes.len() >= core::mem::size_of::<T>());
    // SAFETY: enough bytes, read unaligned; T is plain data (see above).
    unsafe { core::ptr::read_unaligned(bytes.as_ptr().cast::<T>()) }
}

fn exercise_all(bytes: &[u8]) {
    let g: GroundingResult = from_bytes(bytes);
    let _ = g.validate();
    let _ = g.objects().len();
    let q: Query = from_bytes(bytes);
    let _ = (q.validate(), q.text.as_str().len());
    let d: DialogueQuestion = from_bytes(bytes);
    let _ = (
        d.validate(),
        d.kind(),
        d.offered().len(),
        d.text.as_str().len(),
    );
    let a: DialogueAnswer = from_bytes(bytes);
    let _ = (a.validate(), a.kind());
    let m: MotionRequest = from_bytes(bytes);
    let _ = (m.validate(), m.kind());
    let s: MotionStatus = from_bytes(bytes);
    let _ = (s.validate(), s.state(), s.reason(), s.detail.as_str().len());
    let arm: ArmState = from_bytes(bytes);
    let _ = arm.validate();
    let t: TorqueCommand = from_bytes(bytes);
    let _ = t.validate();
    let gc: GripperCommand = from_bytes(bytes);
    let _ = (gc.validate(), gc.action());
    let c: ControllerState = from_bytes(bytes);
    let _ = (c.validate(), c.mode(), c.fault(), c.detail.as_str().len());
    let _ = (
        from_bytes::<StopRequest>(bytes).validate(),
        from_bytes::<ArmRecovery>(bytes).validate(),
    );
    let h: CameraFrameHeader = from_bytes(bytes);
    let _ = h.validate();
    // The payload that came with the header may have any length.
    let payload = &bytes[..bytes.len().min(4096)];
    if let Ok(view) = FrameView::new(&h, payload) {
        let _ = (
            view.rgb_at(0, 0),
            view.depth_m_at(h.width - 1, h.height - 1),
        );
    }
    let mut gate = Gate::new("hostile");
    let _ = gate.admit(&g);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]
    #[test]
    fn random_bytes_never_panic(seed in any::<u64>(), fill in any::<u8>()) {
        // Mostly random bytes, with runs of one byte value so that counts and codes hit their
        // edges (0x00, 0x01, 0xff, ...) often.
        let size = core::mem::size_of::<GroundingResult>();
        let mut bytes = vec![fill; size];
        let mut x = seed | 1;
        for (i, b) in bytes.iter_mut().enumerate() {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            if i % 7 != 0 {
                *b = x as u8;
            }
        }
        exercise_all(&bytes);
    }
}

#[test]
fn the_extreme_patterns_never_panic() {
    let size = core::mem::size_of::<GroundingResult>();
    for fill in [0x00u8, 0x01, 0x7f, 0x80, 0xfe, 0xff] {
        exercise_all(&vec![fill; size]);
    }
}
