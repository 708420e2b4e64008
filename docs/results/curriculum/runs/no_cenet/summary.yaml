# train_run's summary: the run in this folder is finished
epochs_run: 567
best_mean_return: 3614.6356206059454
final_mean_return: 3554.098241608143
final_success_rate: 0.67
seconds: 3085.0220594700854
total_seconds: 3434.9903000000027
validation_seconds: 608.687175448
best_checkpoint: 'results/curriculum/mix13/runs/no_cenet/checkpoints/best.pt'
best_val_checkpoint: 'results/curriculum/mix13/runs/no_cenet/checkpoints/best_val.pt'
best_val_epoch: 525
best_val_successes: 39
best_val_drones: 52
final_checkpoint: 'results/curriculum/mix13/runs/no_cenet/checkpoints/final.pt'
metrics_csv: 'results/curriculum/mix13/runs/no_cenet/metrics.csv'
