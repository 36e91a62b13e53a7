use super::*;

/// A frame whose every byte is `v`, so a sampled frame says which one it was.
fn frame(v: u8) -> Vec<u8> {
    vec![v; FRAME_LEN]
}

/// Pushes an episode of `steps` transitions whose frames are filled with `base`, `base+1`, …
/// and whose reward is the value of frame t; returns the frame handles.
fn episode(buf: &mut PixelReplay, base: u8, steps: u8) -> Vec<FrameId> {
    let mut ids = vec![buf.push_frame(&frame(base)).unwrap()];
    let mut prev_action = [0.0; 2];
    for k in 0..steps {
        let v = base + k + 1;
        ids.push(buf.push_frame(&frame(v)).unwrap());
        let t = ids.len() - 1;
        let action = [f32::from(v), -f32::from(v)];
        buf.push(&PixelTransition {
            prev_frame: ids[t.saturating_sub(2)],
            frame: ids[t - 1],
            next_frame: ids[t],
            prev_action,
            action,
            reward: f32::from(v - 1),
            done: k + 1 == steps,
        })
        .unwrap();
        prev_action = action;
    }
    ids
}

/// Checks that every row of `b` is a consistent transition of [`episode`]'s form.
fn check_rows(b: &PixelBatch) {
    for row in 0..b.len {
        let px = |f: &[u8]| f[row * FRAME_LEN];
        let (p, c, n) = (px(&b.prev_frames), px(&b.frames), px(&b.next_frames));
        for (f, v) in [(&b.prev_frames, p), (&b.frames, c), (&b.next_frames, n)] {
            let whole = &f[row * FRAME_LEN..(row + 1) * FRAME_LEN];
            assert!(whole.iter().all(|&x| x == v), "frame mixes two frames");
        }
        assert_eq!(b.rewards[row], f32::from(c), "reward of frame {c}");
        assert_eq!(n, c + 1, "next frame follows the frame");
        assert!(p == c || p + 1 == c, "previous frame precedes the frame");
        assert_eq!(b.actions[row * 2], f32::from(n));
        let pa = if p == c { 0.0 } else { f32::from(c) };
        assert_eq!(b.prev_actions[row * 2], pa);
    }
}

#[test]
fn consecutive_transitions_share_frames() {
    let mut buf = PixelReplay::new(100).unwrap();
    episode(&mut buf, 0, 10);
    assert_eq!(buf.len(), 10);
    assert_eq!(
        buf.frames_pushed, 11,
        "one frame per step plus the reset frame"
    );
    let mut b = PixelBatch::new(64);
    buf.sample(&mut b, &mut Rng::new(1)).unwrap();
    check_rows(&b);
    assert!(b.done.contains(&1.0) && b.done.contains(&0.0));
}

#[test]
fn overwritten_frames_are_never_sampled() {
    // 8 transitions, 8 + 0 + 3 = 11 frame slots; one-step episodes need 2 frames per
    // transition, so frames run out before transitions and must evict them.
    let mut buf = PixelReplay::new(8).unwrap();
    assert_eq!(buf.frame_slot_count(), 11);
    let mut b = PixelBatch::new(32);
    let mut rng = Rng::new(2);
    for e in 0..40u8 {
        let ids = episode(&mut buf, 3 * e, 1);
        buf.sample(&mut b, &mut rng).unwrap();
        check_rows(&b);
        assert!(
            buf.len() <= 5,
            "11 frames hold at most 5 two-frame episodes"
        );
        assert!(buf.frame(ids[0]).is_some());
    }
    // Long episodes: transitions are the limit and the frame ring keeps up.
    for e in 0..5u8 {
        episode(&mut buf, 130 + 20 * e, 19);
        buf.sample(&mut b, &mut rng).unwrap();
        check_rows(&b);
        assert_eq!(buf.len(), 8);
    }
    let refs: u32 = buf.frame_refs.iter().sum();
    assert_eq!(refs as usize, 3 * buf.len(), "reference counts stay exact");
}

#[test]
fn duplicate_recent_copies_handles_oldest_first() {
    let mut buf = PixelReplay::new(20).unwrap();
    episode(&mut buf, 0, 5);
    let frames_before = buf.frames_pushed;
    assert_eq!(buf.duplicate_recent(3), 3);
    assert_eq!(buf.frames_pushed, frames_before, "no frame is copied");
    assert_eq!(buf.len(), 8);
    let rewards: Vec<f32> = buf.slots.iter().map(|s| s.reward).collect();
    assert_eq!(rewards, [0.0, 1.0, 2.0, 3.0, 4.0, 2.0, 3.0, 4.0]);
    let mut b = PixelBatch::new(64);
    buf.sample(&mut b, &mut Rng::new(3)).unwrap();
    check_rows(&b);
    // More than held: everything once more, then the ring wraps.
    assert_eq!(buf.duplicate_recent(50), 8);
    assert_eq!(buf.duplicate_recent(50), 16);
    assert_eq!(buf.len(), 20);
    buf.sample(&mut b, &mut Rng::new(4)).unwrap();
    check_rows(&b);
    assert_eq!(PixelReplay::new(4).unwrap().duplicate_recent(3), 0);
}

#[test]
fn duplicates_are_dropped_with_their_frames() {
    let mut buf = PixelReplay::new(30).unwrap();
    episode(&mut buf, 0, 10);
    buf.duplicate_recent(10);
    // 30 + 1 + 3 = 34 frame slots, 11 used. 40 more frames without transitions overwrite
    // the episode's frames, and with them drop the originals and the duplicates.
    for _ in 0..40 {
        buf.push_frame(&frame(200)).unwrap();
    }
    assert!(buf.is_empty());
    assert!(buf.frame_refs.iter().all(|&r| r == 0));
    let mut b = PixelBatch::new(4);
    assert!(buf.sample(&mut b, &mut Rng::new(5)).is_err());
}

#[test]
fn bad_inputs_are_errors() {
    assert!(PixelReplay::new(0).is_err());
    assert!(PixelReplay::new(usize::MAX / 2).is_err());
    let mut buf = PixelReplay::new(2).unwrap();
    assert!(buf.push_frame(&[0; 10]).is_err());
    let stale = buf.push_frame(&frame(0)).unwrap();
    for _ in 0..10 {
        buf.push_frame(&frame(1)).unwrap();
    }
    assert!(buf.frame(stale).is_none());
    let fresh = buf.push_frame(&frame(2)).unwrap();
    let mut tr = PixelTransition {
        prev_frame: stale,
        frame: fresh,
        next_frame: fresh,
        prev_action: [0.0; 2],
        action: [0.0; 2],
        reward: 0.0,
        done: false,
    };
    let err = buf.push(&tr).unwrap_err();
    assert!(err.0.contains("previous frame"), "{err}");
    tr.prev_frame = fresh;
    tr.reward = f32::NAN;
    assert!(buf.push(&tr).is_err());
    tr.reward = 1.0;
    buf.push(&tr).unwrap();
    let mut short = PixelBatch::new(2);
    short.frames.pop();
    assert!(buf.sample(&mut short, &mut Rng::new(6)).is_err());
    assert!(buf
        .sample(&mut PixelBatch::new(0), &mut Rng::new(6))
        .is_err());
}

#[test]
fn memory_is_about_one_frame_per_transition() {
    let bytes = PixelReplay::memory_bytes(DEFAULT_PIXEL_REPLAY_CAPACITY).unwrap();
    let per = bytes as f64 / DEFAULT_PIXEL_REPLAY_CAPACITY as f64;
    assert!((24_192.0..1.08 * 24_192.0).contains(&per), "{per}");
    assert!(PixelReplay::memory_bytes(usize::MAX).is_none());
    let per_transition = std::mem::size_of::<Slot>() + 2 * std::mem::size_of::<u32>();
    assert_eq!(per_transition, 44, "the module doc quotes this");
    assert_eq!(bytes / 1_000_000, 257, "the module doc quotes 257 MB");
}
