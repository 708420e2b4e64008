# train_run's summary: the run in this folder is finished
epochs_run: 600
best_mean_return: 3127.879921877086
final_mean_return: 2796.9262697443364
final_success_rate: 0
seconds: 2308.194703189978
total_seconds: 2293.124100000001
validation_seconds: 449.275899034
best_checkpoint: 'results/curriculum/ab/runs/no_cenet/checkpoints/best.pt'
best_val_checkpoint: 'results/curriculum/ab/runs/no_cenet/checkpoints/best_val.pt'
best_val_epoch: 250
best_val_successes: 7
best_val_drones: 30
final_checkpoint: 'results/curriculum/ab/runs/no_cenet/checkpoints/final.pt'
metrics_csv: 'results/curriculum/ab/runs/no_cenet/metrics.csv'
