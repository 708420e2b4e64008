name: small
splat: /abs/small.splat
transform: {scale: 0.5, rotation_wxyz: [0.7071, 0, 0, 0.7071], translation: [1, -2, 0.5]}
bounds: {min: [-1, -1, 0], max: [1, 1, 2]}
start: [0, 0, 1]
start_yaw: 0.5
waypoints: [[0.5, 0, 1]]
goal: [0.9, 0.9, 1]
gate: {center: [0.5, 0, 1], yaw: 1.57, opening: 0.8, frame_width: 0.1}
camera: {width: 32, height: 18, hfov_deg: 90, vfov_deg: 60}
seed: 3
