from quadtrav.ablation.stage import main

main()
