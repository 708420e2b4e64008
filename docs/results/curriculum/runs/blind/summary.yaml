# train_run's summary: the run in this folder is finished
epochs_run: 600
best_mean_return: 3199.509024077952
final_mean_return: 3130.2866872306913
final_success_rate: 0.01
seconds: 1281.0251210470012
total_seconds: 1268.7430000000004
validation_seconds: 360.5097731340001
best_checkpoint: 'results/curriculum/ab/runs/blind/checkpoints/best.pt'
best_val_checkpoint: 'results/curriculum/ab/runs/blind/checkpoints/best_val.pt'
best_val_epoch: 25
best_val_successes: 3
best_val_drones: 30
final_checkpoint: 'results/curriculum/ab/runs/blind/checkpoints/final.pt'
metrics_csv: 'results/curriculum/ab/runs/blind/metrics.csv'
