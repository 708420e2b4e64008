# train_run's summary: the run in this folder is finished
epochs_run: 600
best_mean_return: 3882.832721734047
final_mean_return: 3801.3023262572287
final_success_rate: 0.82
seconds: 2138.92550554402
total_seconds: 2120.634300000001
validation_seconds: 387.3679402259999
best_checkpoint: 'results/curriculum/ab/runs/depth/checkpoints/best.pt'
best_val_checkpoint: 'results/curriculum/ab/runs/depth/checkpoints/best_val.pt'
best_val_epoch: 575
best_val_successes: 24
best_val_drones: 30
final_checkpoint: 'results/curriculum/ab/runs/depth/checkpoints/final.pt'
metrics_csv: 'results/curriculum/ab/runs/depth/metrics.csv'
