# train_run's summary: the run in this folder is finished
epochs_run: 600
best_mean_return: 4062.5111426329613
final_mean_return: 3924.50609919548
final_success_rate: 0.81
seconds: 3572.8362838110147
total_seconds: 3551.358800000002
validation_seconds: 545.5270244239999
best_checkpoint: 'results/curriculum/mix13/runs/depth/checkpoints/best.pt'
best_val_checkpoint: 'results/curriculum/mix13/runs/depth/checkpoints/best_val.pt'
best_val_epoch: 600
best_val_successes: 52
best_val_drones: 52
final_checkpoint: 'results/curriculum/mix13/runs/depth/checkpoints/final.pt'
metrics_csv: 'results/curriculum/mix13/runs/depth/metrics.csv'
