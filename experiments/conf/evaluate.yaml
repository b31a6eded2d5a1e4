# python -m experiments.evaluate checkpoint=<run dir> [episodes=10] [render=true]
checkpoint: ???        # run directory (with checkpoints/) or an exported policy dir (policy.json)
run: 0                 # which vmapped run (seed x ratio) of the checkpoint to evaluate
episodes: 10           # deterministic-policy episodes
seed: 0                # seed of the evaluation episodes' initial states
render: false          # write a video of the first episode (MuJoCo offscreen renderer)
video: null            # video path; null -> <checkpoint>/episode.mp4
render_steps: 500      # frames rendered (at most one episode)
width: 640
height: 480
camera: null           # camera name in the model; null -> the model's first camera, else free
