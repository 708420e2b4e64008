splat: s.ply
bounds: {min: [0, 0, 0], [1, 1]: [1, 1, 1]}
start: [0.5, 0.5, 0.5]
goal: [0.6, 0.5, 0.5]
